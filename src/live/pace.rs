//! [`Pacer`]: holds a simulated run to a multiple of wall-clock time, so a person can watch
//! it live. It only ever delays the loop between steps; the controller never sees the wall
//! clock, so a paced run logs exactly what an unpaced one does.
use std::time::{Duration, Instant};

/// Keeps simulated time at most `factor` times ahead of wall-clock time since the start.
#[derive(Debug, Clone)]
pub struct Pacer {
    factor: f64,
    start: Instant,
}

/// Below this lead over wall-clock time the pacer does not sleep: fewer, longer sleeps.
const SLACK: Duration = Duration::from_millis(2);

impl Pacer {
    /// A pacer running simulated time at `factor` × wall clock (1: real time). `None` for a
    /// factor that is not a positive finite number.
    pub fn new(factor: f64) -> Option<Self> {
        (factor.is_finite() && factor > 0.0).then(|| Pacer {
            factor,
            start: Instant::now(),
        })
    }

    /// The pace factor.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    /// How long to wait before simulated time `sim_t` (s since the start) is due, or `None`
    /// when it is already due (within a small slack).
    pub fn lead(&self, sim_t: f64) -> Option<Duration> {
        let due = Duration::try_from_secs_f64(sim_t.max(0.0) / self.factor).ok()?;
        let elapsed = self.start.elapsed();
        due.checked_sub(elapsed).filter(|lead| *lead > SLACK)
    }

    /// Sleeps until simulated time `sim_t` is due.
    pub fn wait(&self, sim_t: f64) {
        if let Some(lead) = self.lead(sim_t) {
            std::thread::sleep(lead);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_positive_finite_factors() {
        assert!(Pacer::new(0.0).is_none());
        assert!(Pacer::new(-1.0).is_none());
        assert!(Pacer::new(f64::NAN).is_none());
        assert!(Pacer::new(f64::INFINITY).is_none());
        assert_eq!(Pacer::new(2.0).unwrap().factor(), 2.0);
    }

    #[test]
    fn the_lead_is_simulated_time_over_the_factor() {
        let p = Pacer::new(2.0).unwrap();
        // 10 s simulated at 2x are due 5 s after the start: far ahead of the wall clock.
        let lead = p.lead(10.0).unwrap();
        assert!(lead > Duration::from_millis(4900) && lead <= Duration::from_secs(5));
        // The start is due at once.
        assert_eq!(p.lead(0.0), None);
    }
}
