//! Aggregates over the steps of one run or of a group of runs, on top of [`StepTable`]:
//! [`Describe`] (count, mean, standard deviation, min, max, quartiles), [`quantile`],
//! [`Histogram`] (fixed bins), [`BoxStats`] (box-plot statistics), and [`RunAggregate`] /
//! [`group_by`] to apply them per run and per group of runs.
//!
//! Definitions, fixed here so that figures and tables agree:
//!
//! - **Samples** are the defined values of a column ([`StepTable::values`]): every step for
//!   the contact counts, the steps in contact for the forces. Non-finite values (NaN, ±∞:
//!   a broken reading) are left out of every aggregate here and counted in
//!   [`Describe::skipped`].
//! - **Standard deviation** is the population one (divided by n, not n − 1), as in
//!   [`super::Running`], so that [`super::Summary`] can be derived from these aggregates.
//! - **Quantiles** use linear interpolation between order statistics (Hyndman and Fan's
//!   type 7, the default of R, NumPy and polars' `linear`): for sorted samples
//!   x₀ ≤ … ≤ xₙ₋₁ and 0 ≤ p ≤ 1, h = (n − 1)·p and
//!   Q(p) = x⌊h⌋ + (h − ⌊h⌋)·(x⌊h⌋₊₁ − x⌊h⌋). The median is Q(0.5), the quartiles Q(0.25)
//!   and Q(0.75).
//! - **Box plots** (Tukey): the box spans the quartiles, the line is the median, the
//!   whiskers reach the most extreme samples within 1.5 IQR of the box (IQR = Q3 − Q1), so
//!   they end on data; samples beyond the whiskers are outliers.
//! - **Histograms** have `bins` equal bins over `[lo, hi]`: bin i holds
//!   lo + i·w ≤ x < lo + (i + 1)·w with w = (hi − lo) / bins, except that the last bin also
//!   holds x = hi; samples below lo or above hi are counted apart.
//!
//! This module only computes; it never reads a file nor draws.
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::steps::{StepColumn, StepTable};

/// Count, mean, population standard deviation, extremes and quartiles of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Describe {
    /// Finite samples.
    pub count: usize,
    /// Non-finite samples left out.
    pub skipped: usize,
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Smallest sample.
    pub min: f64,
    /// First quartile, Q(0.25).
    pub q1: f64,
    /// Median, Q(0.5).
    pub median: f64,
    /// Third quartile, Q(0.75).
    pub q3: f64,
    /// Largest sample.
    pub max: f64,
}

impl Describe {
    /// The statistics of `values`; `None` when no value is finite.
    pub fn of(values: &[f64]) -> Option<Describe> {
        let sorted = sorted_finite(values);
        let n = sorted.len();
        if n == 0 {
            return None;
        }
        let mean = sorted.iter().sum::<f64>() / n as f64;
        let var = sorted.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        Some(Describe {
            count: n,
            skipped: values.len() - n,
            mean,
            std: var.sqrt(),
            min: sorted[0],
            q1: quantile_sorted(&sorted, 0.25),
            median: quantile_sorted(&sorted, 0.5),
            q3: quantile_sorted(&sorted, 0.75),
            max: sorted[n - 1],
        })
    }
}

/// The finite values of `values`, sorted ascending.
pub fn sorted_finite(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Quantile `p` (0..=1, clamped) of samples sorted ascending, by linear interpolation (see
/// the [module documentation](self)). NaN for an empty slice.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Quantile `p` of the finite values of `values` (unsorted); `None` when none is finite.
pub fn quantile(values: &[f64], p: f64) -> Option<f64> {
    let sorted = sorted_finite(values);
    (!sorted.is_empty()).then(|| quantile_sorted(&sorted, p))
}

/// Box-plot statistics of a sample (Tukey's, see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxStats {
    /// Finite samples.
    pub count: usize,
    /// Median.
    pub median: f64,
    /// First quartile (bottom of the box).
    pub q1: f64,
    /// Third quartile (top of the box).
    pub q3: f64,
    /// Lower whisker: the smallest sample ≥ q1 − 1.5 IQR.
    pub whisker_lo: f64,
    /// Upper whisker: the largest sample ≤ q3 + 1.5 IQR.
    pub whisker_hi: f64,
    /// Samples outside the whiskers, ascending.
    pub outliers: Vec<f64>,
    /// Mean (drawn as a marker by some plots).
    pub mean: f64,
}

impl BoxStats {
    /// Whiskers reach this many interquartile ranges beyond the box.
    pub const WHISKER_IQR: f64 = 1.5;

    /// The statistics of the finite values of `values`; `None` when none is finite.
    pub fn of(values: &[f64]) -> Option<BoxStats> {
        let sorted = sorted_finite(values);
        Self::of_sorted(&sorted)
    }

    /// [`Self::of`] for finite samples already sorted ascending.
    pub fn of_sorted(sorted: &[f64]) -> Option<BoxStats> {
        let n = sorted.len();
        if n == 0 {
            return None;
        }
        let q1 = quantile_sorted(sorted, 0.25);
        let q3 = quantile_sorted(sorted, 0.75);
        let iqr = q3 - q1;
        let (fence_lo, fence_hi) = (q1 - Self::WHISKER_IQR * iqr, q3 + Self::WHISKER_IQR * iqr);
        // The quartiles lie between samples, so some sample is inside each fence.
        let lo = sorted.partition_point(|&x| x < fence_lo);
        let hi = sorted.partition_point(|&x| x <= fence_hi);
        let mut outliers = sorted[..lo].to_vec();
        outliers.extend_from_slice(&sorted[hi..]);
        Some(BoxStats {
            count: n,
            median: quantile_sorted(sorted, 0.5),
            q1,
            q3,
            whisker_lo: sorted[lo.min(n - 1)],
            whisker_hi: sorted[hi.saturating_sub(1).max(lo.min(n - 1))],
            outliers,
            mean: sorted.iter().sum::<f64>() / n as f64,
        })
    }

    /// Smallest value drawn (whisker or outlier).
    pub fn lowest(&self) -> f64 {
        self.outliers
            .first()
            .copied()
            .map_or(self.whisker_lo, |o| o.min(self.whisker_lo))
    }

    /// Largest value drawn (whisker or outlier).
    pub fn highest(&self) -> f64 {
        self.outliers
            .last()
            .copied()
            .map_or(self.whisker_hi, |o| o.max(self.whisker_hi))
    }
}

/// A histogram could not be set up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HistogramError {
    /// The range is empty, reversed or not finite.
    #[error("histogram range [{lo}, {hi}] is not a finite interval with lo < hi")]
    BadRange {
        /// Lower edge.
        lo: f64,
        /// Upper edge.
        hi: f64,
    },
    /// Zero bins.
    #[error("a histogram needs at least one bin")]
    NoBins,
}

/// A histogram with fixed, equal bins (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin.
    pub hi: f64,
    /// Samples per bin.
    pub counts: Vec<u64>,
    /// Samples below `lo`.
    pub below: u64,
    /// Samples above `hi`.
    pub above: u64,
    /// Non-finite samples.
    pub skipped: u64,
}

impl Histogram {
    /// An empty histogram of `bins` bins over `[lo, hi]`.
    pub fn new(lo: f64, hi: f64, bins: usize) -> Result<Histogram, HistogramError> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(HistogramError::BadRange { lo, hi });
        }
        if bins == 0 {
            return Err(HistogramError::NoBins);
        }
        Ok(Histogram {
            lo,
            hi,
            counts: vec![0; bins],
            below: 0,
            above: 0,
            skipped: 0,
        })
    }

    /// The histogram of `values`.
    pub fn of(values: &[f64], lo: f64, hi: f64, bins: usize) -> Result<Histogram, HistogramError> {
        let mut h = Histogram::new(lo, hi, bins)?;
        for &x in values {
            h.push(x);
        }
        Ok(h)
    }

    /// Adds a sample.
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            self.skipped += 1;
        } else if x < self.lo {
            self.below += 1;
        } else if x > self.hi {
            self.above += 1;
        } else {
            let bins = self.counts.len();
            let i = ((x - self.lo) / self.width()).floor() as usize;
            self.counts[i.min(bins - 1)] += 1;
        }
    }

    /// Width of a bin.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo) / self.counts.len() as f64
    }

    /// The `bins + 1` bin edges.
    pub fn edges(&self) -> Vec<f64> {
        let w = self.width();
        (0..=self.counts.len())
            .map(|i| {
                if i == self.counts.len() {
                    self.hi
                } else {
                    self.lo + i as f64 * w
                }
            })
            .collect()
    }

    /// Samples inside `[lo, hi]`.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
}

/// The [`Describe`] of every numeric column of one or more runs pooled: the per-run
/// figures of `palpate summary` (contacts, desired contacts, maximum and average force)
/// and more.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunAggregate {
    /// Steps.
    pub steps: usize,
    /// Steps with at least one contact.
    pub steps_in_contact: usize,
    /// Contacts per step.
    pub contacts: Option<Describe>,
    /// Desired contacts per step.
    pub desired_contacts: Option<Describe>,
    /// Undesired contacts per step.
    pub undesired_contacts: Option<Describe>,
    /// Maximum contact force per step in contact (N).
    pub max_force: Option<Describe>,
    /// Average contact force per step in contact (N).
    pub avg_force: Option<Describe>,
    /// Maximum undesired contact force per step with an undesired contact (N).
    pub undesired_force_max: Option<Describe>,
}

impl RunAggregate {
    /// The aggregate of one run.
    pub fn of(table: &StepTable) -> RunAggregate {
        Self::pooled(std::iter::once(table))
    }

    /// The aggregate of the steps of several runs pooled together (each step weighs the
    /// same, whichever run it comes from).
    pub fn pooled<'a>(tables: impl IntoIterator<Item = &'a StepTable> + Clone) -> RunAggregate {
        let d = |col| Describe::of(&pooled_values(tables.clone(), col));
        RunAggregate {
            steps: tables.clone().into_iter().map(StepTable::len).sum(),
            steps_in_contact: tables
                .clone()
                .into_iter()
                .map(StepTable::steps_in_contact)
                .sum(),
            contacts: d(StepColumn::Contacts),
            desired_contacts: d(StepColumn::DesiredContacts),
            undesired_contacts: d(StepColumn::UndesiredContacts),
            max_force: d(StepColumn::MaxForce),
            avg_force: d(StepColumn::AvgForce),
            undesired_force_max: d(StepColumn::UndesiredForceMax),
        }
    }

    /// The statistics of one column.
    pub fn column(&self, col: StepColumn) -> Option<&Describe> {
        match col {
            StepColumn::Contacts => self.contacts.as_ref(),
            StepColumn::DesiredContacts => self.desired_contacts.as_ref(),
            StepColumn::UndesiredContacts => self.undesired_contacts.as_ref(),
            StepColumn::MaxForce => self.max_force.as_ref(),
            StepColumn::AvgForce => self.avg_force.as_ref(),
            StepColumn::UndesiredForceMax => self.undesired_force_max.as_ref(),
        }
    }
}

/// The values of `col` of several tables, concatenated in order.
pub fn pooled_values<'a>(
    tables: impl IntoIterator<Item = &'a StepTable>,
    col: StepColumn,
) -> Vec<f64> {
    let mut v = Vec::new();
    for t in tables {
        v.extend(t.values(col));
    }
    v
}

/// Groups `items` by `key`, keeping the items' order inside each group; groups come in key
/// order.
pub fn group_by<T, K: Ord>(
    items: impl IntoIterator<Item = T>,
    key: impl Fn(&T) -> K,
) -> BTreeMap<K, Vec<T>> {
    let mut groups: BTreeMap<K, Vec<T>> = BTreeMap::new();
    for item in items {
        groups.entry(key(&item)).or_default().push(item);
    }
    groups
}
