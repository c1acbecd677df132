//! Qhull as an independent reference for the tests of the GWS (the production path is
//! [`super::hull`] and [`super::epsilon`]): its merged facets, their volume (option `FA`),
//! and the exact support of each merged facet's normal.

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::hull::DIM;

/// Why Qhull gave no hull.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum HullFailure {
    /// The points do not span 6-D (rank check, or a Qhull precision/singularity
    /// failure); the message says why.
    Degenerate(String),
    /// Qhull failed for another reason.
    Qhull(String),
}

/// A hull facet `{x : normal·x + offset = 0}` with outward unit normal: the hull is
/// on the side `normal·x + offset ≤ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Facet {
    pub normal: [f64; 6],
    pub offset: f64,
}

/// The hull's facets and volume.
#[derive(Debug, Clone)]
pub(crate) struct QhullHull {
    pub facets: Vec<Facet>,
    pub volume: f64,
}
/// Runs Qhull (default options, output captured) on full-rank points.
///
/// The facets' hyperplanes and the volume come from Qhull: the volume is what option
/// `FA` reports (`qh_getarea`: the facets' areas from an interior point, each
/// non-simplicial facet triangulated from its centrum). Not triangulating the output
/// (`Qt`) keeps the merged facets, about a quarter faster for a 12-contact grasp with the
/// same volume.
pub(crate) fn run_qhull(points: &[[f64; 6]]) -> Result<QhullHull, HullFailure> {
    let coords: Vec<f64> = points.iter().flatten().copied().collect();

    // The qhull crate may panic (for example if it cannot create the temporary
    // files that capture Qhull's output): never let that escape.
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<QhullHull, HullFailure> {
        // `compute(false)`: run the stages ourselves so that a failure is read while
        // the Qhull instance is alive. (The builder's own compute path converts errors
        // with `QhError::into_static`, which prints to stderr when it discards the
        // facet an error refers to.)
        let mut qh = qhull::Qh::builder()
            .compute(false)
            .capture_stdout(true)
            .capture_stderr(true)
            .triangulate(false)
            .build_managed(DIM, coords)
            .map_err(|e| classify_qhull_error(&e))?;
        qh.compute().map_err(|e| classify_qhull_error(&e))?;
        qh.prepare_output().map_err(|e| classify_qhull_error(&e))?;

        let mut facets = Vec::with_capacity(qh.num_facets());
        for facet in qh.facets() {
            let Some(normal) = facet.normal() else {
                return Err(HullFailure::Qhull("facet without hyperplane".into()));
            };
            let norm = normal.iter().map(|a| a * a).sum::<f64>().sqrt();
            if normal.len() != DIM || !norm.is_finite() || norm <= 0.0 {
                return Err(HullFailure::Qhull("facet with an invalid normal".into()));
            }
            let mut unit = [0.0; DIM];
            for (u, a) in unit.iter_mut().zip(normal) {
                *u = a / norm;
            }
            facets.push(Facet {
                normal: unit,
                offset: facet.offset() / norm,
            });
        }
        // SAFETY: `qh` is alive and its hull computed; qh_getarea only reads the facet
        // list and writes the facets' areas and the totals.
        let volume = unsafe {
            let raw = qhull::Qh::raw_ptr(&qh);
            qh_getarea(raw, (*raw).facet_list);
            (*raw).totvol
        };
        Ok(QhullHull { facets, volume })
    }));
    outcome.unwrap_or_else(|_| Err(HullFailure::Qhull("the qhull crate panicked".into())))
}

extern "C" {
    /// Qhull's `qh_getarea` (geom2_r.c): areas of the facets and the hull's total area
    /// and volume (`qh->totarea`, `qh->totvol`), as for option `FA`.
    fn qh_getarea(qh: *mut qhull::sys::qhT, facetlist: *mut qhull::sys::facetT);
}

/// Sorts a Qhull error into degenerate geometry (input, singular, precision,
/// topology and wide-facet errors: with fixed options these come from the data) and
/// other failures.
fn classify_qhull_error(e: &qhull::QhError<'_>) -> HullFailure {
    let code = e.kind.error_code();
    let first_line = e
        .error_message
        .as_deref()
        .and_then(|m| m.lines().map(str::trim).find(|l| !l.is_empty()))
        .unwrap_or("no message");
    let message = format!("qhull error {code}: {first_line}");
    match code {
        1 | 2 | 3 | 7 | 8 => {
            HullFailure::Degenerate(format!("the wrenches do not span 6-D robustly ({message})"))
        }
        _ => HullFailure::Qhull(message),
    }
}
