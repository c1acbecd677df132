//! Tactile coverage of a ground-truth surface: the fraction of its area (estimated with
//! area-uniform samples) that lies within a distance `d` of some tactile point; and the
//! same at a list of times, from each sample's first-covered time, or online with
//! [`CoverageTracker`].
use super::error::{check_positive, ReconError};
use super::knn::PointIndex;
use super::proximity::ProximityTree;
use super::sample::sample_surface;
use crate::model::mesh::TriMesh;
use serde::{Deserialize, Serialize};

/// Options of the coverage measures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoverageOptions {
    /// A surface sample is covered when a tactile point lies within this distance (m,
    /// default 0.005).
    pub distance: f64,
    /// Surface samples (default 20 000, at least 1; the standard error of the estimate is
    /// at most `0.5/√samples`, 0.0035 here).
    pub samples: usize,
    /// Seed of the sampling (default 0).
    pub seed: u64,
}

impl Default for CoverageOptions {
    fn default() -> Self {
        CoverageOptions {
            distance: 0.005,
            samples: 20_000,
            seed: 0,
        }
    }
}

impl CoverageOptions {
    fn check(&self) -> Result<(), ReconError> {
        check_positive("coverage.distance", self.distance)?;
        if self.samples == 0 {
            return Err(ReconError::option("coverage.samples", "must be at least 1"));
        }
        Ok(())
    }

    fn samples_of(&self, ground_truth: &TriMesh) -> Result<Vec<[f64; 3]>, ReconError> {
        self.check()?;
        Ok(sample_surface(ground_truth, self.samples, self.seed)?.points)
    }
}

fn check_finite(points: &[[f64; 3]]) -> Result<(), ReconError> {
    match points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        Some(i) => Err(ReconError::InvalidInput(format!(
            "tactile point {i} is not finite"
        ))),
        None => Ok(()),
    }
}

/// Fraction of `ground_truth`'s area within `opts.distance` of a point of `points`
/// (0 without points).
pub fn coverage(
    ground_truth: &TriMesh,
    points: &[[f64; 3]],
    opts: &CoverageOptions,
) -> Result<f64, ReconError> {
    let samples = opts.samples_of(ground_truth)?;
    check_finite(points)?;
    let tree = ProximityTree::new(points, None)?;
    Ok(covered_fraction(&tree, &samples, opts.distance))
}

/// The fraction of `samples` within `distance` of a point of `tree`: exactly the test of
/// the nearest point's distance, `√s ≤ d` (as `PointIndex::nearest` gives it), without
/// finding that point.
fn covered_fraction(tree: &ProximityTree, samples: &[[f64; 3]], distance: f64) -> f64 {
    let covered = samples
        .iter()
        .filter(|s| tree.any(s, |s2| s2.max(0.0).sqrt() <= distance))
        .count();
    covered as f64 / samples.len() as f64
}

/// Errors for `times` that do not fit `points` (checked after the points).
fn check_times(points: &[[f64; 3]], times: &[f64]) -> Result<(), ReconError> {
    if times.len() != points.len() {
        return Err(ReconError::InvalidInput(format!(
            "{} times for {} points",
            times.len(),
            points.len()
        )));
    }
    check_finite(points)?;
    if let Some(i) = times.iter().position(|t| t.is_nan()) {
        return Err(ReconError::InvalidInput(format!("time {i} is NaN")));
    }
    Ok(())
}

/// For each sample, the earliest time of a point within `distance` of it (`+∞` if none).
pub fn first_covered_times(
    samples: &[[f64; 3]],
    points: &[[f64; 3]],
    times: &[f64],
    distance: f64,
) -> Result<Vec<f64>, ReconError> {
    check_times(points, times)?;
    let tree = ProximityTree::new(points, Some(times))?;
    Ok(first_times(&tree, samples, distance))
}

/// For each of `samples`, the earliest time of a point of `tree` within `distance`:
/// exactly the test of a radius query, `s ≤ d²` (as `PointIndex::within_unsorted` makes
/// it; nothing is within a negative or NaN distance), without listing the points.
fn first_times(tree: &ProximityTree, samples: &[[f64; 3]], distance: f64) -> Vec<f64> {
    if !(distance >= 0.0) {
        return vec![f64::INFINITY; samples.len()];
    }
    let d2 = distance * distance;
    samples
        .iter()
        .map(|s| tree.earliest(s, |s2| s2 <= d2))
        .collect()
}

/// The coverage by the points felt by each of `query_times`, from the samples'
/// first-covered times `first` (sorted in place).
fn fractions_by(first: &mut [f64], query_times: &[f64]) -> Vec<f64> {
    first.sort_by(f64::total_cmp);
    let n = first.len() as f64;
    query_times
        .iter()
        .map(|&t| first.partition_point(|&x| x <= t) as f64 / n)
        .collect()
}

/// Coverage (as in [`coverage`]) by the points recorded at or before each of
/// `query_times` (in any order; one result per query time). Each surface sample is
/// assigned its first-covered time once, so the cost does not grow with the number of
/// query times.
pub fn coverage_over_time(
    ground_truth: &TriMesh,
    points: &[[f64; 3]],
    times: &[f64],
    query_times: &[f64],
    opts: &CoverageOptions,
) -> Result<Vec<f64>, ReconError> {
    let samples = opts.samples_of(ground_truth)?;
    let mut first = first_covered_times(&samples, points, times, opts.distance)?;
    Ok(fractions_by(&mut first, query_times))
}

/// [`coverage`] and, with `times`, [`CoverageMilestones::compute`] of a run that lasted
/// `run_end` seconds (the default milestones without times), from one set of surface
/// samples and one tree over the points: the same figures as the two calls, at the cost of
/// one.
pub fn coverage_and_milestones(
    ground_truth: &TriMesh,
    points: &[[f64; 3]],
    times: Option<&[f64]>,
    run_end: f64,
    opts: &CoverageOptions,
) -> Result<(f64, CoverageMilestones), ReconError> {
    let samples = opts.samples_of(ground_truth)?;
    check_finite(points)?;
    if let Some(t) = times {
        check_times(points, t)?;
    }
    let tree = ProximityTree::new(points, times)?;
    let full = covered_fraction(&tree, &samples, opts.distance);
    let milestones = match times {
        None => CoverageMilestones::default(),
        Some(_) => {
            let mut first = first_times(&tree, &samples, opts.distance);
            CoverageMilestones::at(&fractions_by(&mut first, &COVERAGE_MILESTONES), run_end)
        }
    };
    Ok((full, milestones))
}

/// The times at which runs report their coverage (s): the `coverage_10s`, `coverage_25s`
/// and `coverage_50s` of `palpate recon --json` and of the experiment tables.
pub const COVERAGE_MILESTONES: [f64; 3] = [10.0, 25.0, 50.0];

/// Coverage by the points felt up to each of [`COVERAGE_MILESTONES`]; `None` for a time
/// after the end of the run. Its JSON keys are a public interface.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CoverageMilestones {
    /// Coverage after 10 s.
    pub coverage_10s: Option<f64>,
    /// Coverage after 25 s.
    pub coverage_25s: Option<f64>,
    /// Coverage after 50 s.
    pub coverage_50s: Option<f64>,
}

impl CoverageMilestones {
    /// The milestones of a run that lasted `run_end` seconds, whose tactile `points` were
    /// felt at `times`.
    pub fn compute(
        ground_truth: &TriMesh,
        points: &[[f64; 3]],
        times: &[f64],
        run_end: f64,
        opts: &CoverageOptions,
    ) -> Result<Self, ReconError> {
        let v = coverage_over_time(ground_truth, points, times, &COVERAGE_MILESTONES, opts)?;
        Ok(CoverageMilestones::at(&v, run_end))
    }

    /// The milestones from the coverage `v` at each of [`COVERAGE_MILESTONES`], for a run
    /// that lasted `run_end` seconds.
    fn at(v: &[f64], run_end: f64) -> Self {
        // A little slack: a 50 s run's last step is at 50 s minus one time step.
        let at = |k: usize| (COVERAGE_MILESTONES[k] <= run_end + 0.01).then(|| v[k]);
        CoverageMilestones {
            coverage_10s: at(0),
            coverage_25s: at(1),
            coverage_50s: at(2),
        }
    }

    /// The values in the order of [`COVERAGE_MILESTONES`].
    pub fn values(&self) -> [Option<f64>; 3] {
        [self.coverage_10s, self.coverage_25s, self.coverage_50s]
    }
}

/// Online coverage: feed tactile points as they arrive, read the covered fraction at any
/// time. Each sample is marked once; a point costs one radius query over the samples.
#[derive(Debug)]
pub struct CoverageTracker {
    index: PointIndex,
    covered: Vec<bool>,
    count: usize,
    distance: f64,
}

impl CoverageTracker {
    /// A tracker over samples of `ground_truth` drawn per `opts`, nothing covered yet.
    pub fn new(ground_truth: &TriMesh, opts: &CoverageOptions) -> Result<Self, ReconError> {
        let samples = opts.samples_of(ground_truth)?;
        Ok(CoverageTracker {
            index: PointIndex::new(&samples),
            covered: vec![false; samples.len()],
            count: 0,
            distance: opts.distance,
        })
    }

    /// Marks the samples within the coverage distance of `p`; returns how many were newly
    /// covered (a non-finite point covers nothing).
    pub fn add_point(&mut self, p: [f64; 3]) -> usize {
        if !p.iter().all(|c| c.is_finite()) {
            return 0;
        }
        let mut new = 0;
        for (i, _) in self.index.within_unsorted(&p, self.distance) {
            if !self.covered[i] {
                self.covered[i] = true;
                new += 1;
            }
        }
        self.count += new;
        new
    }

    /// Adds several points; returns how many samples were newly covered.
    pub fn add_points(&mut self, points: &[[f64; 3]]) -> usize {
        points.iter().map(|p| self.add_point(*p)).sum()
    }

    /// The covered fraction so far.
    pub fn coverage(&self) -> f64 {
        self.count as f64 / self.covered.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::super::sample::sample_surface;
    use super::*;

    /// A UV sphere of radius `r`, outward faces.
    pub(crate) fn uv_sphere(r: f64, n_lat: usize, n_lon: usize) -> TriMesh {
        use std::f64::consts::PI;
        let mut m = TriMesh::default();
        m.vertices.push([0.0, 0.0, -r]);
        for i in 1..n_lat {
            let th = PI * i as f64 / n_lat as f64 - PI / 2.0;
            for j in 0..n_lon {
                let ph = 2.0 * PI * j as f64 / n_lon as f64;
                m.vertices.push([
                    r * th.cos() * ph.cos(),
                    r * th.cos() * ph.sin(),
                    r * th.sin(),
                ]);
            }
        }
        m.vertices.push([0.0, 0.0, r]);
        let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + j % n_lon) as u32;
        let top = (m.vertices.len() - 1) as u32;
        for j in 0..n_lon {
            m.faces.push([0, ring(1, j + 1), ring(1, j)]);
            m.faces
                .push([top, ring(n_lat - 1, j), ring(n_lat - 1, j + 1)]);
        }
        for i in 1..n_lat - 1 {
            for j in 0..n_lon {
                let (a, b, c, d) = (
                    ring(i, j),
                    ring(i, j + 1),
                    ring(i + 1, j + 1),
                    ring(i + 1, j),
                );
                m.faces.push([a, b, c]);
                m.faces.push([a, c, d]);
            }
        }
        m
    }

    #[test]
    fn full_and_half_coverage() {
        let gt = uv_sphere(0.05, 40, 80);
        assert!(gt.signed_volume() > 0.0);
        let dense = sample_surface(&gt, 20_000, 77).unwrap_or_default().points;
        let o = CoverageOptions::default();
        let full = coverage(&gt, &dense, &o).unwrap_or(0.0);
        assert!(full >= 0.99, "{full}");
        let half: Vec<[f64; 3]> = dense.iter().copied().filter(|p| p[0] > 0.0).collect();
        let c = coverage(&gt, &half, &o).unwrap_or(0.0);
        // Half the sphere plus the band x ∈ (−d, 0]: (r + d) / 2r = 0.55 (Archimedes).
        assert!((c - 0.55).abs() <= 0.015, "{c}");
        let tight = CoverageOptions {
            distance: 0.002,
            ..o.clone()
        };
        let c2 = coverage(&gt, &half, &tight).unwrap_or(0.0);
        assert!((c2 - 0.52).abs() <= 0.015, "{c2}");
        assert!((c2 - 0.5).abs() <= 0.05);
        assert_eq!(coverage(&gt, &[], &o).unwrap_or(-1.0), 0.0);
    }

    /// Coverage by a nearest-neighbour query per sample (the direct computation).
    fn direct_coverage(samples: &[[f64; 3]], points: &[[f64; 3]], d: f64) -> f64 {
        let index = PointIndex::new(points);
        let covered = samples
            .iter()
            .filter(|s| matches!(index.nearest(s), Some((_, x)) if x <= d))
            .count();
        covered as f64 / samples.len() as f64
    }

    /// First-covered times by a radius query per sample (the direct computation).
    fn direct_first_times(
        samples: &[[f64; 3]],
        points: &[[f64; 3]],
        times: &[f64],
        d: f64,
    ) -> Vec<f64> {
        let index = PointIndex::new(points);
        samples
            .iter()
            .map(|s| {
                index
                    .within_unsorted(s, d)
                    .iter()
                    .map(|&(i, _)| times[i])
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    #[test]
    fn a_cloud_of_duplicates_gives_the_figures_of_the_direct_computation() {
        use rand::{Rng, SeedableRng};
        let gt = uv_sphere(0.05, 20, 40);
        let o = CoverageOptions {
            samples: 4000,
            ..CoverageOptions::default()
        };
        let d = o.distance;
        let samples = sample_surface(&gt, o.samples, o.seed)
            .unwrap_or_default()
            .points;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut pts = Vec::new();
        // Spots felt thousands of times (as a tactile cloud), some exact duplicates.
        for k in 0..6 {
            let c = samples[97 * k];
            let spread = [1e-7, 1e-5, 3e-4, 2e-3][k % 4];
            for _ in 0..3000 {
                pts.push(c.map(|x| x + spread * rng.gen_range(-1.0..1.0)));
            }
            pts.extend(std::iter::repeat_n(c, 500));
        }
        // Points at the coverage distance of a sample, where rounding decides.
        let mut at_boundary = Vec::new();
        for k in 0..200 {
            let s = samples[13 * k + 1];
            let u: [f64; 3] = [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.5];
            let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let p = [0, 1, 2].map(|a| s[a] + d * u[a] / n);
            at_boundary.push(
                super::super::proximity::squared_distance(&p, &s)
                    .sqrt()
                    .total_cmp(&d),
            );
            pts.extend(std::iter::repeat_n(p, 50));
        }
        // Both sides of the boundary occur: a test that gets it wrong fails.
        use std::cmp::Ordering::*;
        assert!(at_boundary.contains(&Greater), "{at_boundary:?}");
        assert!(at_boundary.iter().any(|o| *o != Greater), "{at_boundary:?}");
        let times: Vec<f64> = (0..pts.len()).map(|_| rng.gen_range(0.0..60.0)).collect();

        let want = direct_coverage(&samples, &pts, d);
        assert!(want > 0.01 && want < 0.5, "{want}");
        assert_eq!(coverage(&gt, &pts, &o).unwrap_or(-1.0), want);
        let first = direct_first_times(&samples, &pts, &times, d);
        assert_eq!(
            first_covered_times(&samples, &pts, &times, d).unwrap_or_default(),
            first
        );
        let q = [5.0, 10.0, 25.0, 50.0, 60.0];
        let by_time = fractions_by(&mut first.clone(), &q);
        // (The radius test `s ≤ d²` and the nearest-distance test `√s ≤ d` may disagree on
        // the points placed at the boundary: the full coverage only nearly matches.)
        assert!(by_time[0] < by_time[3], "{by_time:?}");
        assert!((by_time[4] - want).abs() <= 0.01, "{by_time:?} {want}");
        assert_eq!(
            coverage_over_time(&gt, &pts, &times, &q, &o).unwrap_or_default(),
            by_time
        );
        // The shared evaluation gives the figures of the two separate ones.
        let (c, m) = coverage_and_milestones(&gt, &pts, Some(&times), 60.0, &o)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, want);
        assert_eq!(
            m.values(),
            [Some(by_time[1]), Some(by_time[2]), Some(by_time[3])]
        );
        assert_eq!(
            Some(m),
            CoverageMilestones::compute(&gt, &pts, &times, 60.0, &o).ok()
        );
        let (c, m) =
            coverage_and_milestones(&gt, &pts, None, 60.0, &o).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((c, m), (want, CoverageMilestones::default()));
        assert!(coverage_and_milestones(&gt, &pts, Some(&times[1..]), 60.0, &o).is_err());
    }

    #[test]
    fn milestones_count_the_points_felt_by_then_and_stop_at_the_run_end() {
        let gt = uv_sphere(0.05, 20, 40);
        let pts = sample_surface(&gt, 3000, 5).unwrap_or_default().points;
        // Felt over 60 s, in azimuth order.
        let times: Vec<f64> = pts
            .iter()
            .map(|p| 30.0 + 30.0 * p[1].atan2(p[0]) / std::f64::consts::PI)
            .collect();
        let o = CoverageOptions {
            samples: 4000,
            ..CoverageOptions::default()
        };
        let m = CoverageMilestones::compute(&gt, &pts, &times, 60.0, &o).unwrap_or_default();
        let v = coverage_over_time(&gt, &pts, &times, &COVERAGE_MILESTONES, &o).unwrap_or_default();
        assert_eq!(m.values(), [Some(v[0]), Some(v[1]), Some(v[2])]);
        assert!(
            v[0] > 0.0 && v[0] < v[1] && v[1] < v[2] && v[2] < 1.0,
            "{v:?}"
        );
        // A 30 s run has no 50 s figure (and its last step at 30 s minus dt still counts).
        let short = CoverageMilestones::compute(&gt, &pts, &times, 29.999, &o).unwrap_or_default();
        assert_eq!(short.values(), [Some(v[0]), Some(v[1]), None]);
        let json = serde_json::to_string(&short).unwrap_or_default();
        assert!(json.contains("\"coverage_50s\":null"), "{json}");
    }

    #[test]
    fn coverage_over_time_is_monotone_and_matches_static() {
        let gt = uv_sphere(0.05, 20, 40);
        let pts = sample_surface(&gt, 3000, 5).unwrap_or_default().points;
        // Time = azimuth: the sphere is swept around z.
        let times: Vec<f64> = pts.iter().map(|p| p[1].atan2(p[0])).collect();
        let o = CoverageOptions {
            samples: 5000,
            ..CoverageOptions::default()
        };
        let q = [-4.0, -1.0, 0.0, 1.0, 4.0, -2.0];
        let c = coverage_over_time(&gt, &pts, &times, &q, &o).unwrap_or_default();
        assert_eq!(c.len(), q.len());
        assert_eq!(c[0], 0.0);
        assert!(c[1] < c[2] && c[2] < c[3] && c[3] < c[4] && c[5] < c[1]);
        let full = coverage(&gt, &pts, &o).unwrap_or(0.0);
        assert_eq!(c[4], full);
        for &t in &q {
            let upto: Vec<[f64; 3]> = pts
                .iter()
                .zip(&times)
                .filter(|(_, &s)| s <= t)
                .map(|(p, _)| *p)
                .collect();
            let want = coverage(&gt, &upto, &o).unwrap_or(0.0);
            let got = c[q.iter().position(|&x| x == t).unwrap_or(0)];
            assert_eq!(got, want, "t = {t}");
        }
        // The online tracker agrees with the offline measure.
        let mut tr = CoverageTracker::new(&gt, &o).unwrap_or_else(|e| panic!("{e}"));
        tr.add_points(&pts);
        assert_eq!(tr.coverage(), full);
        assert_eq!(tr.add_points(&pts), 0);
        assert!(coverage_over_time(&gt, &pts, &times[1..], &q, &o).is_err());
    }
}
