//! Coverage-seeking exploration: a second way of choosing where the hand goes next, beside
//! the paper's fixed waypoints (Appendix A). The paper names "an exploration strategy that
//! maximises the information gained" as future work; this one seeks the part of the object
//! the skin has not felt yet.
//!
//! The planner knows two things only: the centre it was told to explore around (the
//! approach target, the same centre the waypoint strategy places its waypoints around) and
//! the contacts the skin reports, step by step. It never sees the object.
//!
//! - **Felt surface.** Every contact position marks a voxel (edge
//!   [`CoverageStrategyOptions::voxel`], the coverage distance by default) as felt.
//! - **View-sphere frontier.** The directions around the centre are split into
//!   [`CoverageStrategyOptions::directions`] cells (a Fibonacci sphere). Each new felt
//!   voxel counts for the cell its direction falls in. The next target is the cell with the
//!   lowest cost: its felt count, plus [`fail_cost`](CoverageStrategyOptions::fail_cost)
//!   per earlier attempt at it that failed, plus
//!   [`angle_cost`](CoverageStrategyOptions::angle_cost) per radian away from where the
//!   skin is now (near frontier first), among cells at least
//!   [`min_angle_deg`](CoverageStrategyOptions::min_angle_deg) away. The target point is
//!   that direction, [`target_margin`](CoverageStrategyOptions::target_margin) beyond the
//!   farthest felt point; the exploration slides the hand towards it across the surface
//!   (Eqs. A.4–A.6) as it does towards a waypoint.
//! - **Reached, timed out.** A target is reached when the skin's direction comes within
//!   [`reach_angle`] of it; it failed when `exploration.waypoint_timeout` passes first.
//! - **Escape.** When fewer than [`stuck_voxels`](CoverageStrategyOptions::stuck_voxels)
//!   new voxels were felt in [`stuck_after`](CoverageStrategyOptions::stuck_after) seconds
//!   (a local minimum: the hand wedged in a concavity, or rubbing the same patch), the target counts as failed,
//!   the hand lifts off along the median normal for
//!   [`lift_time`](CoverageStrategyOptions::lift_time) and until the skin lets go, moves
//!   round, clear of the felt surface, to the new target's direction
//!   ([`transit_time`](CoverageStrategyOptions::transit_time) at most), and approaches the
//!   centre from there until it touches again.
//!
//! The planner's state is a pure function of the controller's inputs, so a replay
//! reproduces every target. Felt voxels sit in a hash set that is only queried, never
//! iterated: its order cannot reach an output.
use std::collections::{HashSet, VecDeque};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::Contact;

/// How the exploration chooses where the hand goes (`exploration.strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// The paper's: the task's fixed waypoints, tracked in turn (Appendix A).
    #[default]
    Waypoints,
    /// Seek what the skin has not felt (this module).
    Coverage,
}

impl Strategy {
    /// Name used in configs, logs and tables.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Waypoints => "waypoints",
            Strategy::Coverage => "coverage",
        }
    }

    /// Whether this is the default (the config leaves it out then).
    pub fn is_default(&self) -> bool {
        *self == Strategy::default()
    }
}

/// Options of the coverage strategy (`[exploration.coverage]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoverageStrategyOptions {
    /// Edge of the voxels that mark felt surface (m). Default 0.005, the coverage distance
    /// of `palpate recon`.
    pub voxel: f64,
    /// Direction cells around the centre. Default 96: cells about 21° across.
    pub directions: usize,
    /// Lowest elevation of a target direction (degrees above the centre's horizontal
    /// plane). Default 20: the hand comes from above and cannot reach under the object.
    pub min_elevation_deg: f64,
    /// Distance of the target points beyond the farthest felt point (m). Default 0.05.
    pub target_margin: f64,
    /// A new target is at least this far from the skin's current direction (degrees).
    /// Default 25.
    pub min_angle_deg: f64,
    /// Cost of one radian between the skin's direction and a cell, in felt voxels.
    /// Default 8.
    pub angle_cost: f64,
    /// Cost of one failed attempt at a cell, in felt voxels. Default 40.
    pub fail_cost: f64,
    /// Fewer than [`stuck_voxels`](Self::stuck_voxels) new voxels felt in this long (s)
    /// while in contact starts an escape. Default 2.5.
    pub stuck_after: f64,
    /// See [`stuck_after`](Self::stuck_after); 1 means "no new voxel". Default 5: sliding
    /// on slowly is not progress enough.
    pub stuck_voxels: usize,
    /// Escape: time spent lifting off along the median normal (s), and on until the skin
    /// has let go, for at most three times as long. Default 0.8.
    pub lift_time: f64,
    /// Escape: longest time spent moving clear to the new target's direction (s).
    /// Default 3.
    pub transit_time: f64,
    /// Escape: length of the reference step while lifting off (m). Default 0.02.
    pub escape_gain: f64,
    /// Escape: length of the reference step while moving round to the new direction (m):
    /// with `exploration.approach_kp` it sets how fast the hand moves, and how hard it
    /// touches what it meets on the way. Default 0.01.
    pub transit_gain: f64,
    /// Escape: how far outside the farthest felt point the hand moves clear (m).
    /// Default 0.06.
    pub clearance: f64,
    /// Escape: length of the reference step while approaching the centre again (m): with
    /// `exploration.approach_kp` it sets how hard the hand lands. Default 0.002.
    pub landing_gain: f64,
}

impl Default for CoverageStrategyOptions {
    fn default() -> Self {
        CoverageStrategyOptions {
            voxel: 0.005,
            directions: 96,
            min_elevation_deg: 20.0,
            target_margin: 0.05,
            min_angle_deg: 25.0,
            angle_cost: 8.0,
            fail_cost: 40.0,
            stuck_after: 2.5,
            stuck_voxels: 5,
            lift_time: 0.8,
            transit_time: 3.0,
            escape_gain: 0.02,
            transit_gain: 0.01,
            clearance: 0.06,
            landing_gain: 0.002,
        }
    }
}

impl CoverageStrategyOptions {
    /// Whether these are the defaults (the config leaves them out then).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The options that must be finite and positive, by key (for validation).
    pub fn positive(&self) -> [(&'static str, f64); 12] {
        [
            ("exploration.coverage.voxel", self.voxel),
            ("exploration.coverage.target_margin", self.target_margin),
            ("exploration.coverage.stuck_after", self.stuck_after),
            ("exploration.coverage.lift_time", self.lift_time),
            ("exploration.coverage.transit_time", self.transit_time),
            ("exploration.coverage.escape_gain", self.escape_gain),
            ("exploration.coverage.clearance", self.clearance),
            ("exploration.coverage.fail_cost", self.fail_cost),
            ("exploration.coverage.directions", self.directions as f64),
            (
                "exploration.coverage.stuck_voxels",
                self.stuck_voxels as f64,
            ),
            ("exploration.coverage.landing_gain", self.landing_gain),
            ("exploration.coverage.transit_gain", self.transit_gain),
        ]
    }

    /// The options that must be finite and non-negative, by key.
    pub fn nonneg(&self) -> [(&'static str, f64); 2] {
        [
            ("exploration.coverage.min_angle_deg", self.min_angle_deg),
            ("exploration.coverage.angle_cost", self.angle_cost),
        ]
    }
}

/// One direction cell of the view sphere.
#[derive(Debug, Clone, PartialEq)]
struct Cell {
    dir: Vector3<f64>,
    felt: u32,
    failed: u32,
}

/// Where an escape is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EscapeStage {
    /// Lifting off the surface along the reverse of this median normal.
    Lift {
        /// The median normal when the escape began (towards the surface).
        normal: Vector3<f64>,
    },
    /// Moving clear to this point, outside the felt surface in the new target's direction.
    Transit {
        /// The point (world frame, m).
        to: Vector3<f64>,
    },
    /// Moving from the transit point towards the centre until a contact.
    Approach,
}

/// What the planner asks of the exploration this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CoverageCommand {
    /// Slide across the surface towards this point, like towards a waypoint.
    Track(Vector3<f64>),
    /// Escape: see [`EscapeStage`].
    Escape(EscapeStage),
}

/// The planner's state, carried from step to step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoverageState {
    felt: HashSet<[i64; 3]>,
    cells: Vec<Cell>,
    radius: f64,
    target: Option<usize>,
    target_since: f64,
    /// Since when progress is counted (start, end of an escape).
    progress_since: f64,
    /// Times of the latest new voxels since then (at most `stuck_voxels`).
    recent: VecDeque<f64>,
    escape: Option<(EscapeStage, f64)>,
    /// Whether the skin lost every contact since the escape began.
    separated: bool,
    escapes: u32,
}

/// `n` nearly evenly spread unit vectors (the Fibonacci sphere), deterministic.
pub fn fibonacci_sphere(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * i as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// A target cell is reached when the skin's direction is this close to it (rad): 0.75 of
/// the cells' spacing `√(4π/n)`, a little more than the largest distance from any direction
/// to its nearest cell on the Fibonacci sphere.
pub fn reach_angle(n: usize) -> f64 {
    0.75 * (4.0 * std::f64::consts::PI / n as f64).sqrt()
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos()
}

impl CoverageState {
    /// Felt voxels so far.
    pub fn felt_voxels(&self) -> usize {
        self.felt.len()
    }

    /// Escapes so far.
    pub fn escapes(&self) -> u32 {
        self.escapes
    }

    /// The cell being sought (the `waypoint` of the step record).
    pub fn target(&self) -> Option<usize> {
        self.target
    }

    /// Failed attempts at cell `k`.
    pub fn failures(&self, k: usize) -> u32 {
        self.cells.get(k).map_or(0, |c| c.failed)
    }

    /// Felt voxels counted for cell `k`.
    pub fn cell_felt(&self, k: usize) -> u32 {
        self.cells.get(k).map_or(0, |c| c.felt)
    }

    /// The unit direction of cell `k` (after the first step).
    pub fn cell_dir(&self, k: usize) -> Option<Vector3<f64>> {
        self.cells.get(k).map(|c| c.dir)
    }

    fn cell_of(&self, u: &Vector3<f64>) -> usize {
        let mut best = (0, f64::NEG_INFINITY);
        for (k, c) in self.cells.iter().enumerate() {
            let d = c.dir.dot(u);
            if d > best.1 {
                best = (k, d);
            }
        }
        best.0
    }

    /// Marks the contacts' voxels as felt; returns how many were new.
    fn feel(&mut self, centre: &Vector3<f64>, contacts: &[Contact], voxel: f64) -> usize {
        let mut new = 0;
        for c in contacts {
            if !c.pos.iter().all(|x| x.is_finite()) {
                continue;
            }
            let key = [0, 1, 2].map(|k| (c.pos[k] / voxel).floor() as i64);
            if !self.felt.insert(key) {
                continue;
            }
            new += 1;
            let r = c.pos - centre;
            let d = r.norm();
            self.radius = self.radius.max(d);
            if d > 1e-9 {
                let k = self.cell_of(&(r / d));
                self.cells[k].felt += 1;
            }
        }
        new
    }

    /// The cell of lowest cost seen from direction `from` (see the module docs).
    fn choose(&self, from: &Vector3<f64>, o: &CoverageStrategyOptions) -> Option<usize> {
        let min_angle = o.min_angle_deg.to_radians();
        let min_z = o.min_elevation_deg.to_radians().sin();
        let mut best: Option<(usize, f64)> = None;
        for (k, c) in self.cells.iter().enumerate() {
            let a = angle(&c.dir, from);
            if c.dir.z < min_z || a < min_angle {
                continue;
            }
            let cost = c.felt as f64 + o.fail_cost * c.failed as f64 + o.angle_cost * a;
            if best.is_none_or(|(_, b)| cost < b) {
                best = Some((k, cost));
            }
        }
        best.map(|(k, _)| k)
    }

    fn target_point(&self, centre: &Vector3<f64>, k: usize, margin: f64) -> Vector3<f64> {
        centre + self.cells[k].dir * (self.radius + margin)
    }

    fn retarget(&mut self, t: f64, from: &Vector3<f64>, o: &CoverageStrategyOptions) {
        self.target = self.choose(from, o);
        self.target_since = t;
    }

    /// One planner step at time `t`: feels `contacts`, updates the target, and says what
    /// the exploration should do. `skin` is where the hand touches (the mean contact
    /// position, or the end-effector without contacts); `normal` the median normal, if any.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        centre: &Vector3<f64>,
        skin: &Vector3<f64>,
        contacts: &[Contact],
        normal: Option<&Vector3<f64>>,
        timeout: f64,
        o: &CoverageStrategyOptions,
    ) -> CoverageCommand {
        if self.cells.len() != o.directions {
            self.cells = fibonacci_sphere(o.directions)
                .into_iter()
                .map(|dir| Cell {
                    dir,
                    felt: 0,
                    failed: 0,
                })
                .collect();
            self.restart_progress(t);
        }
        for _ in 0..self.feel(centre, contacts, o.voxel) {
            self.recent.push_back(t);
            if self.recent.len() > o.stuck_voxels {
                self.recent.pop_front();
            }
        }
        let r = skin - centre;
        let from = if r.norm() > 1e-9 {
            r.normalize()
        } else {
            Vector3::z()
        };
        if let Some(cmd) = self.escape_step(t, centre, &from, contacts, o) {
            return cmd;
        }
        match self.target {
            None => self.retarget(t, &from, o),
            Some(k) => {
                let reached = angle(&self.cells[k].dir, &from) < reach_angle(o.directions);
                if reached {
                    self.retarget(t, &from, o);
                } else if t - self.target_since > timeout {
                    self.cells[k].failed += 1;
                    self.retarget(t, &from, o);
                }
            }
        }
        let window = t - o.stuck_after;
        let stuck = !contacts.is_empty()
            && self.progress_since < window
            && (self.recent.len() < o.stuck_voxels || self.recent[0] < window);
        if let (true, Some(n)) = (stuck, normal) {
            if let Some(k) = self.target {
                self.cells[k].failed += 1;
            }
            self.retarget(t, &from, o);
            self.escapes += 1;
            self.restart_progress(t);
            let stage = EscapeStage::Lift { normal: *n };
            self.escape = Some((stage, t));
            self.separated = false;
            return CoverageCommand::Escape(stage);
        }
        match self.target {
            Some(k) => CoverageCommand::Track(self.target_point(centre, k, o.target_margin)),
            None => CoverageCommand::Track(*skin),
        }
    }

    /// Advances an escape under way; `None` when there is none (or it just ended).
    fn escape_step(
        &mut self,
        t: f64,
        centre: &Vector3<f64>,
        from: &Vector3<f64>,
        contacts: &[Contact],
        o: &CoverageStrategyOptions,
    ) -> Option<CoverageCommand> {
        let (stage, since) = self.escape?;
        self.separated |= contacts.is_empty();
        let next = match stage {
            // Lift for `lift_time`, and on until the skin is off the surface (at most three
            // times as long: a hand that cannot let go explores on towards the new target
            // rather than drag its fingers round the object).
            EscapeStage::Lift { .. }
                if t - since < o.lift_time
                    || (!self.separated && t - since < 3.0 * o.lift_time) =>
            {
                return Some(CoverageCommand::Escape(stage))
            }
            EscapeStage::Lift { .. } if !self.separated => {
                self.end_escape(t);
                return None;
            }
            EscapeStage::Lift { .. } => {
                let k = self.target.unwrap_or_else(|| self.cell_of(from));
                EscapeStage::Transit {
                    to: self.target_point(centre, k, o.clearance),
                }
            }
            // A contact while approaching, or while moving clear once the hand was off the
            // surface, ends the escape: explore on. (Fingers still dragging on the surface
            // after the lift do not.)
            EscapeStage::Transit { .. } | EscapeStage::Approach
                if !contacts.is_empty()
                    && (self.separated || matches!(stage, EscapeStage::Approach)) =>
            {
                self.end_escape(t);
                return None;
            }
            EscapeStage::Transit { .. } if t - since < o.transit_time => {
                return Some(CoverageCommand::Escape(stage))
            }
            EscapeStage::Transit { .. } => EscapeStage::Approach,
            EscapeStage::Approach => return Some(CoverageCommand::Escape(stage)),
        };
        self.escape = Some((next, t));
        Some(CoverageCommand::Escape(next))
    }

    /// Ends the escape at `t`: exploration goes on towards the target, with a fresh
    /// timeout and progress window.
    fn end_escape(&mut self, t: f64) {
        self.escape = None;
        self.target_since = t;
        self.restart_progress(t);
    }

    fn restart_progress(&mut self, t: f64) {
        self.progress_since = t;
        self.recent.clear();
    }

    /// Ends the transit early once the hand is at its point (called by the exploration,
    /// which knows where the hand is).
    pub fn transit_arrived(&mut self, t: f64) {
        if let Some((EscapeStage::Transit { .. }, _)) = self.escape {
            self.escape = Some((EscapeStage::Approach, t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn contact(pos: Vector3<f64>, normal: Vector3<f64>) -> Contact {
        Contact {
            link: 0,
            pos,
            normal,
            force: 1.0,
            jac: DMatrix::zeros(3, 1),
        }
    }

    /// A contact on a sphere of radius 0.1 about the origin, in direction `u`.
    fn on_sphere(u: Vector3<f64>) -> Contact {
        let u = u.normalize();
        contact(u * 0.1, -u)
    }

    #[test]
    fn fibonacci_sphere_is_unit_and_spread() {
        let d = fibonacci_sphere(96);
        assert!(d.iter().all(|v| (v.norm() - 1.0).abs() < 1e-12));
        // Every direction has a cell within the angle at which a target counts as reached.
        let half = reach_angle(96);
        for u in fibonacci_sphere(1000) {
            let nearest = d.iter().map(|c| angle(c, &u)).fold(f64::INFINITY, f64::min);
            assert!(nearest < half, "{nearest} >= {half}");
        }
        let mean: Vector3<f64> = d.iter().sum::<Vector3<f64>>() / 96.0;
        assert!(mean.norm() < 0.02);
    }

    #[test]
    fn the_target_is_where_nothing_was_felt() {
        let o = CoverageStrategyOptions::default();
        let mut s = CoverageState::default();
        let c = Vector3::zeros();
        // The skin feels a patch around +x.
        let patch: Vec<Contact> = (0..40)
            .map(|i| {
                let a = (i as f64 / 40.0 - 0.5) * 0.8;
                on_sphere(Vector3::new(1.0, a.sin(), (a * 1.7).sin() * 0.5))
            })
            .collect();
        let skin = Vector3::new(0.1, 0.0, 0.0);
        let cmd = s.step(0.0, &c, &skin, &patch, Some(&-Vector3::x()), 8.0, &o);
        let CoverageCommand::Track(p) = cmd else {
            panic!("{cmd:?}")
        };
        let k = s.target().expect("a target");
        assert_eq!(s.cell_felt(k), 0, "targets an unfelt cell");
        let a = angle(&(p / p.norm()), &Vector3::x()).to_degrees();
        assert!(a >= o.min_angle_deg, "{a}");
        // Near frontier first: closer than the far side of the sphere.
        assert!(a < 90.0, "{a}");
        // Beyond the felt surface.
        assert!(p.norm() > 0.1 + 0.9 * o.target_margin);
        assert!(s.felt_voxels() > 10);
    }

    #[test]
    fn a_stuck_hand_escapes_and_tries_elsewhere() {
        let o = CoverageStrategyOptions::default();
        let mut s = CoverageState::default();
        let c = Vector3::zeros();
        let same = vec![on_sphere(Vector3::new(1.0, 0.0, 0.3))];
        let skin = same[0].pos;
        let n = same[0].normal;
        let dt = 0.001;
        let mut t = 0.0;
        let mut first_target = None;
        let mut escaped_at = None;
        // The same contact, step after step: nothing new is felt.
        while t < 10.0 {
            let cmd = s.step(t, &c, &skin, &same, Some(&n), 100.0, &o);
            first_target.get_or_insert(s.target());
            if let CoverageCommand::Escape(EscapeStage::Lift { normal }) = cmd {
                assert_eq!(normal, n);
                escaped_at = Some(t);
                break;
            }
            t += dt;
        }
        let at = escaped_at.expect("no escape within 10 s");
        assert!((at - o.stuck_after).abs() < 2.0 * dt, "escaped at {at}");
        assert_eq!(s.escapes(), 1);
        let old = first_target.flatten().expect("a target");
        assert_eq!(s.failures(old), 1, "the stuck target counts as failed");
        assert_ne!(s.target(), Some(old), "a new target");
        // Lift, then move clear, then approach; a contact ends the escape.
        let mut stages = Vec::new();
        let lifted = t + o.lift_time + dt;
        while t < lifted + 0.01 {
            t += dt;
            if let CoverageCommand::Escape(st) = s.step(t, &c, &skin, &[], None, 100.0, &o) {
                stages.push(std::mem::discriminant(&st));
            }
        }
        let transit = std::mem::discriminant(&EscapeStage::Transit { to: c });
        assert_eq!(stages.last(), Some(&transit));
        let CoverageCommand::Escape(EscapeStage::Transit { to }) =
            s.step(t, &c, &skin, &[], None, 100.0, &o)
        else {
            panic!("not in transit")
        };
        let k = s.target().expect("target");
        let dir = s.cell_dir(k).expect("dir");
        assert!(
            (to - dir * (0.1 + o.clearance)).norm() < 1e-6,
            "clear of the felt surface"
        );
        s.transit_arrived(t);
        assert!(matches!(
            s.step(t + dt, &c, &skin, &[], None, 100.0, &o),
            CoverageCommand::Escape(EscapeStage::Approach)
        ));
        let touch = vec![on_sphere(dir)];
        assert!(matches!(
            s.step(
                t + 2.0 * dt,
                &c,
                &touch[0].pos,
                &touch,
                Some(&touch[0].normal),
                100.0,
                &o
            ),
            CoverageCommand::Track(_)
        ));
    }

    #[test]
    fn new_surface_keeps_the_hand_going() {
        let o = CoverageStrategyOptions::default();
        let mut s = CoverageState::default();
        let c = Vector3::zeros();
        // The contact slides around the equator: always new voxels, never an escape.
        let mut t = 0.0;
        while t < 10.0 {
            let a: f64 = t * 0.5;
            let touch = vec![on_sphere(Vector3::new(a.cos(), a.sin(), 0.2))];
            let cmd = s.step(
                t,
                &c,
                &touch[0].pos,
                &touch,
                Some(&touch[0].normal),
                8.0,
                &o,
            );
            assert!(matches!(cmd, CoverageCommand::Track(_)), "{t}: {cmd:?}");
            t += 0.001;
        }
        assert_eq!(s.escapes(), 0);
    }

    #[test]
    fn the_transit_goes_round_the_felt_surface() {
        use super::super::exploration::transit_step;
        let c = Vector3::new(0.5, 0.0, 0.2);
        // From the near side, at 12 cm, to the far side at 20 cm, 2 cm at a time.
        let mut p = c + Vector3::new(-0.12, 0.01, 0.0);
        let to = c + Vector3::new(0.2, 0.0, 0.0);
        let mut n = 0;
        while (to - p).norm() > 1e-6 && n < 1000 {
            let s = transit_step(&c, &p, &to, 0.02);
            assert!(s.norm() <= 0.02 + 1e-12);
            p += s;
            assert!((p - c).norm() > 0.115, "through the object at {p:?}");
            n += 1;
        }
        assert!((to - p).norm() < 1e-6, "not there after {n} steps");
        assert!(n < 60, "{n} steps");
        // Exactly opposite: over the top.
        let s = transit_step(&c, &(c - Vector3::x() * 0.2), &to, 0.02);
        assert!(s.z > 0.019, "{s:?}");
    }

    #[test]
    fn unreachable_directions_are_never_targets() {
        let o = CoverageStrategyOptions::default();
        let mut s = CoverageState::default();
        let c = Vector3::zeros();
        let touch = vec![on_sphere(Vector3::z())];
        let min_z = o.min_elevation_deg.to_radians().sin();
        for i in 0..200 {
            // Each attempt times out at once: the planner walks through the cells.
            s.step(i as f64, &c, &touch[0].pos, &touch, None, 0.5, &o);
            let k = s.target().expect("target");
            assert!(s.cell_dir(k).expect("dir").z >= min_z);
        }
    }
}
