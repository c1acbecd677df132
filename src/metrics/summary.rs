//! Per-run figures computed from a log alone (`palpate summary`): contacts per step and the
//! maximum and average contact force per step, as in the paper's Figure 5 and Table 3.
use serde::{Deserialize, Serialize};

use super::stats::{Running, Stats};
use crate::log::{RunHeader, StepContacts, StepForces, StepFrame};

/// Contacts per step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactStats {
    /// Mean over steps.
    pub mean: f64,
    /// Standard deviation over steps.
    pub std: f64,
    /// Fewest contacts in a step.
    pub min: f64,
    /// Most contacts in a step.
    pub max: f64,
}

/// Maximum contact force per step (N), over steps with a contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaxForceStats {
    /// Mean over steps.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Largest force seen.
    pub max: f64,
}

/// Average contact force per step (N), over steps with a contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AvgForceStats {
    /// Mean over steps.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
}

/// What the safety guard did over a run (steps it recorded: every step of a robot run, the
/// interventions of a simulated one).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GuardStats {
    /// Steps in which the guard held the robot (stale or non-finite data, a fault).
    pub held_steps: u64,
    /// Steps per kind of intervention (`start_gating`, `torque_rate`, ...), by name.
    pub interventions: std::collections::BTreeMap<String, u64>,
}

/// The summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Hand controller.
    pub controller: String,
    /// Hand variant.
    pub hand: String,
    /// Object.
    pub object: String,
    /// Seed.
    pub seed: u64,
    /// Steps in the log.
    pub steps: u64,
    /// Simulated time covered (s).
    pub sim_time_s: f64,
    /// Wall-clock time of the run (s), when the log recorded it.
    pub wall_time_s: Option<f64>,
    /// sim_time_s / wall_time_s.
    pub real_time_factor: Option<f64>,
    /// Contacts per step.
    pub contacts: ContactStats,
    /// Desired contacts (C∩D) per step.
    pub desired_contacts: ContactStats,
    /// Maximum contact force per step.
    pub max_force_n: MaxForceStats,
    /// Average contact force per step.
    pub avg_force_n: AvgForceStats,
    /// Steps with at least one contact.
    pub steps_in_contact: u64,
    /// Program version that wrote the log.
    pub version: String,
    /// Whether the log ended early (truncated or killed run).
    pub truncated: bool,
    /// What the safety guard did.
    #[serde(default)]
    pub guard: GuardStats,
    /// Coverage of the object after 10, 25 and 50 s, for the exploration experiments'
    /// tables (filled by `palpate experiment` from the log; `None` elsewhere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<crate::recon::CoverageMilestones>,
}

/// Accumulates a summary step by step.
#[derive(Debug, Clone, Default)]
pub struct SummaryBuilder {
    steps: u64,
    contacts: Running,
    desired: Running,
    max_force: Running,
    avg_force: Running,
    guard: GuardStats,
}

impl SummaryBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one step.
    pub fn push(&mut self, f: &StepFrame) {
        self.push_parts(f.contacts.iter().map(|c| (c.force, c.desired)));
        self.push_guard(f.guard.as_ref());
    }

    fn push_guard(&mut self, g: Option<&crate::log::GuardRecord>) {
        let Some(g) = g else { return };
        if g.state == "holding" || g.state == "faulted" {
            self.guard.held_steps += 1;
        }
        for name in &g.interventions {
            *self.guard.interventions.entry(name.clone()).or_insert(0) += 1;
        }
    }

    /// Adds one step decoded without its joint-space vectors; its desired contacts are the
    /// contacts flagged `desired` (C∩D, as the run loop writes them).
    pub fn push_contacts(&mut self, f: &StepContacts) {
        self.push_parts(f.contacts.iter().map(|c| (c.force, c.desired)));
        self.push_guard(f.guard.as_ref());
    }

    /// Adds one step decoded as its contacts' forces only ([`StepForces`]).
    pub fn push_forces(&mut self, f: &StepForces) {
        self.push_parts(f.contacts.iter().map(|c| (c.force, c.desired)));
        self.push_guard(f.guard.as_ref());
    }

    /// Adds a step of contacts given as (force, desired).
    fn push_parts(&mut self, contacts: impl Iterator<Item = (f64, bool)> + Clone) {
        let n = contacts.clone().count();
        let desired = contacts.clone().filter(|c| c.1).count();
        self.steps += 1;
        self.contacts.push(n as f64);
        self.desired.push(desired as f64);
        if let Some((max, avg)) = super::steps::max_and_mean(contacts.map(|c| c.0)) {
            self.max_force.push(max);
            self.avg_force.push(avg);
        }
    }

    /// The summary, with the run's header and the wall time if known.
    pub fn finish(&self, header: &RunHeader, wall_time_s: Option<f64>, truncated: bool) -> Summary {
        let sim_time_s = if self.steps == 0 {
            0.0
        } else {
            self.steps as f64 * header.dt
        };
        let c: Stats = self.contacts.stats();
        let d: Stats = self.desired.stats();
        let mf = self.max_force.stats();
        let af = self.avg_force.stats();
        Summary {
            scenario: header.scenario.clone(),
            controller: header.controller.clone(),
            hand: header.hand.clone(),
            object: header.object.clone(),
            seed: header.seed,
            steps: self.steps,
            sim_time_s,
            wall_time_s,
            real_time_factor: wall_time_s.filter(|w| *w > 0.0).map(|w| sim_time_s / w),
            contacts: ContactStats {
                mean: c.mean,
                std: c.std,
                min: c.min,
                max: c.max,
            },
            desired_contacts: ContactStats {
                mean: d.mean,
                std: d.std,
                min: d.min,
                max: d.max,
            },
            max_force_n: MaxForceStats {
                mean: mf.mean,
                std: mf.std,
                max: mf.max,
            },
            avg_force_n: AvgForceStats {
                mean: af.mean,
                std: af.std,
            },
            steps_in_contact: self.max_force.count(),
            version: header.version.clone(),
            truncated,
            guard: self.guard.clone(),
            coverage: None,
        }
    }
}

impl Summary {
    /// A human-readable multi-line rendering.
    pub fn to_text(&self) -> String {
        let mut text = self.contact_text();
        if self.guard.held_steps > 0 || !self.guard.interventions.is_empty() {
            let kinds: Vec<String> = self
                .guard
                .interventions
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            text.push_str(&format!(
                "\nsafety guard          {} steps held; steps with: {}",
                self.guard.held_steps,
                kinds.join(", ")
            ));
        }
        text
    }

    fn contact_text(&self) -> String {
        let wall = match (self.wall_time_s, self.real_time_factor) {
            (Some(w), Some(r)) => format!("{w:.2} s wall, {r:.1}x real time"),
            _ => "wall time not recorded".to_string(),
        };
        format!(
            "{} / {} / {} / {} seed {}: {} steps, {:.2} s simulated, {}{}\n\
             contacts per step     {:.2} ± {:.2} (range {}–{})\n\
             max force per step    {:.3} ± {:.3} N (largest {:.3} N)\n\
             avg force per step    {:.3} ± {:.3} N\n\
             steps in contact      {} of {}",
            self.scenario,
            self.controller,
            self.hand,
            self.object,
            self.seed,
            self.steps,
            self.sim_time_s,
            wall,
            if self.truncated {
                " (log incomplete: damaged or truncated)"
            } else {
                ""
            },
            self.contacts.mean,
            self.contacts.std,
            self.contacts.min,
            self.contacts.max,
            self.max_force_n.mean,
            self.max_force_n.std,
            self.max_force_n.max,
            self.avg_force_n.mean,
            self.avg_force_n.std,
            self.steps_in_contact,
            self.steps
        )
    }
}

/// Summarises a log file, streaming it. A damaged log is summarised up to the damage and
/// the damage is returned beside the summary; a log that cannot be opened or has no header
/// is an error.
pub fn summarize_log(
    path: &std::path::Path,
) -> Result<(Summary, Option<crate::log::LogError>), crate::log::LogError> {
    let mut reader = crate::log::LogReader::open(path)?;
    let mut builder = SummaryBuilder::new();
    let mut damage = None;
    while let Some(step) = reader.next_step_as::<StepForces>() {
        match step {
            Ok(f) => builder.push_forces(&f),
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    let wall = reader.footer().map(|f| f.wall_time_s);
    let summary = builder.finish(reader.header(), wall, damage.is_some());
    Ok((summary, damage))
}
