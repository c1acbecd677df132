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
    /// Contacts per step over the contact window only: from the first step with a contact
    /// to the last (the paper's statistics are "during the exploration"; a run's approach
    /// through free air and its retreat count as zero contacts in [`Self::contacts`]).
    /// `None` when no step has a contact. The force statistics need no window: they are
    /// over the steps with a contact already.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_window: Option<ContactWindow>,
    /// The fraction of steps each robot link is in contact, in the robot's link order
    /// (every link of the log's robot, touching or not).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub link_contact: Vec<LinkContact>,
    /// Coverage of the object after 10, 25 and 50 s, for the exploration experiments'
    /// tables (filled by `palpate experiment` from the log; `None` elsewhere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<crate::recon::CoverageMilestones>,
}

/// Contacts per step from a run's first contact to its last ([`Summary::contact_window`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactWindow {
    /// Index (from 0) of the first step with a contact.
    pub first_step: u64,
    /// Index of the last step with a contact.
    pub last_step: u64,
    /// Contacts per step over the window.
    pub contacts: ContactStats,
}

/// How often one link is in contact ([`Summary::link_contact`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkContact {
    /// Link (MuJoCo body) name.
    pub link: String,
    /// Steps with this link in contact, over all steps.
    pub fraction: f64,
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
    /// Steps in contact per link index.
    link_steps: Vec<u64>,
    /// The window's bounds so far, its sums of contacts and squared contacts (integers, so
    /// exact), and the steps without contact inside it and since its last contact.
    first: Option<u64>,
    last: u64,
    sum: f64,
    sum_sq: f64,
    max_in_window: f64,
    min_nonzero: f64,
    zeros_after_first: u64,
    zeros_since_last: u64,
}

impl SummaryBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one step.
    pub fn push(&mut self, f: &StepFrame) {
        self.push_links(f.contacts.iter().map(|c| c.link));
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
        self.push_links(f.contacts.iter().map(|c| c.link));
        self.push_parts(f.contacts.iter().map(|c| (c.force, c.desired)));
        self.push_guard(f.guard.as_ref());
    }

    /// Adds one step decoded as its contacts' forces only ([`StepForces`]).
    pub fn push_forces(&mut self, f: &StepForces) {
        self.push_links(f.contacts.iter().map(|c| c.link));
        self.push_parts(f.contacts.iter().map(|c| (c.force, c.desired)));
        self.push_guard(f.guard.as_ref());
    }

    /// Counts the step's links in contact (each link once a step). A link index beyond
    /// any robot's (a damaged log) is not counted rather than grown into.
    fn push_links(&mut self, links: impl Iterator<Item = usize> + Clone) {
        const MAX_LINKS: usize = 4096;
        for (k, l) in links.clone().enumerate() {
            if l >= MAX_LINKS || links.clone().take(k).any(|m| m == l) {
                continue;
            }
            if self.link_steps.len() <= l {
                self.link_steps.resize(l + 1, 0);
            }
            self.link_steps[l] += 1;
        }
    }

    /// Adds a step of contacts given as (force, desired).
    fn push_parts(&mut self, contacts: impl Iterator<Item = (f64, bool)> + Clone) {
        let n = contacts.clone().count();
        let desired = contacts.clone().filter(|c| c.1).count();
        if n > 0 {
            let x = n as f64;
            if self.first.is_none() {
                self.first = Some(self.steps);
                self.min_nonzero = x;
            }
            self.zeros_since_last = 0;
            self.last = self.steps;
            self.sum += x;
            self.sum_sq += x * x;
            self.max_in_window = self.max_in_window.max(x);
            self.min_nonzero = self.min_nonzero.min(x);
        } else if self.first.is_some() {
            self.zeros_after_first += 1;
            self.zeros_since_last += 1;
        }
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
            contact_window: self.window(),
            link_contact: self.link_contact(header),
            coverage: None,
        }
    }

    fn window(&self) -> Option<ContactWindow> {
        let first = self.first?;
        let w = (self.last - first + 1) as f64;
        let mean = self.sum / w;
        let zeros_inside = self.zeros_after_first - self.zeros_since_last;
        Some(ContactWindow {
            first_step: first,
            last_step: self.last,
            contacts: ContactStats {
                mean,
                std: (self.sum_sq / w - mean * mean).max(0.0).sqrt(),
                min: if zeros_inside > 0 {
                    0.0
                } else {
                    self.min_nonzero
                },
                max: self.max_in_window,
            },
        })
    }

    /// The fractions per link of the header's robot (by index when the header has no
    /// readable robot).
    fn link_contact(&self, header: &RunHeader) -> Vec<LinkContact> {
        let names: Vec<String> =
            serde_json::from_str::<crate::model::RobotSpec>(&header.robot_json)
                .map(|r| r.links.into_iter().map(|l| l.name).collect())
                .unwrap_or_default();
        let n = names.len().max(self.link_steps.len());
        let steps = self.steps.max(1) as f64;
        (0..n)
            .map(|l| LinkContact {
                link: names.get(l).cloned().unwrap_or_else(|| format!("link {l}")),
                fraction: self.link_steps.get(l).copied().unwrap_or(0) as f64 / steps,
            })
            .collect()
    }
}

impl Summary {
    /// A human-readable multi-line rendering.
    pub fn to_text(&self) -> String {
        let mut text = self.contact_text();
        if let Some(w) = self.contact_window {
            if w.last_step + 1 - w.first_step < self.steps {
                text.push_str(&format!(
                    "\ncontacts, first to last contact {:.2} ± {:.2} (steps {}–{} of {})",
                    w.contacts.mean, w.contacts.std, w.first_step, w.last_step, self.steps
                ));
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::ContactForce;

    fn step(links: &[usize]) -> StepForces {
        StepForces {
            step: 0,
            contacts: links
                .iter()
                .map(|&link| ContactForce {
                    link,
                    force: 0.5 + link as f64,
                    desired: true,
                })
                .collect(),
            guard: None,
        }
    }

    fn header() -> RunHeader {
        RunHeader {
            dt: 0.001,
            ..RunHeader::default()
        }
    }

    /// Steps: 2 without contact, then 3, 0, 1 and 3 contacts (the last twice on one link),
    /// then 3 without: the window is steps 2–5 (4 steps, 7 contacts, squares
    /// 9 + 0 + 1 + 9), its minimum 0 (the empty step inside it); link fractions count each
    /// link once a step.
    #[test]
    fn the_contact_window_and_link_fractions_follow_their_definitions() {
        let mut b = SummaryBuilder::new();
        let steps: [&[usize]; 9] = [&[], &[], &[1, 2, 3], &[], &[2], &[2, 2, 0], &[], &[], &[]];
        for s in steps {
            b.push_forces(&step(s));
        }
        let s = b.finish(&header(), None, false);
        let w = s.contact_window.expect("a window");
        assert_eq!((w.first_step, w.last_step), (2, 5));
        assert_eq!(w.contacts.mean, 7.0 / 4.0);
        let var: f64 = 19.0 / 4.0 - 1.75 * 1.75;
        assert!((w.contacts.std - var.sqrt()).abs() < 1e-15);
        assert_eq!((w.contacts.min, w.contacts.max), (0.0, 3.0));
        assert!((s.contacts.mean - 7.0 / 9.0).abs() < 1e-15);
        let f: Vec<(String, f64)> = s
            .link_contact
            .iter()
            .map(|l| (l.link.clone(), l.fraction))
            .collect();
        assert_eq!(
            f,
            [
                ("link 0".to_string(), 1.0 / 9.0),
                ("link 1".to_string(), 1.0 / 9.0),
                ("link 2".to_string(), 3.0 / 9.0),
                ("link 3".to_string(), 1.0 / 9.0),
            ]
        );
        // No contact at all: no window.
        let mut empty = SummaryBuilder::new();
        empty.push_forces(&step(&[]));
        assert!(empty
            .finish(&header(), None, false)
            .contact_window
            .is_none());
    }

    /// A window without an empty step inside has the fewest contacts of its steps as its
    /// minimum.
    #[test]
    fn a_window_without_gaps_has_its_smallest_count_as_minimum() {
        let mut b = SummaryBuilder::new();
        for s in [&[][..], &[1, 2], &[1], &[1, 2, 3], &[]] {
            b.push_forces(&step(s));
        }
        let w = b.finish(&header(), None, false).contact_window.unwrap();
        assert_eq!((w.first_step, w.last_step, w.contacts.min), (1, 3, 1.0));
    }
}
