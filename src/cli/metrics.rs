//! `palpate metrics gws`: Grasp Wrench Space volume and epsilon of a grasp, from a log at a
//! given time or from a file of contacts (one grasp, or many: a JSON array or JSON lines,
//! one result per grasp).
use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use palpate::experiment::grasp::grasp_measurements;
use palpate::metrics::grasp::gws_at;
use palpate::metrics::gws::{
    GraspContacts, GraspFile, GwsConvention, GwsEpsilon, GwsError, GwsOptions, GwsResult,
};

use super::{print_line, CliError};

/// `palpate metrics ...`.
#[derive(Debug, Subcommand)]
pub enum MetricsCommand {
    /// GWS volume and epsilon (L1, linearised friction cones) of a logged step or of a
    /// contacts file.
    Gws(GwsArgs),
}

/// Arguments of `palpate metrics gws`.
#[derive(Debug, Args)]
pub struct GwsArgs {
    /// The MCAP log (its object must be a built-in one: its centre of mass is the centre).
    log: Option<PathBuf>,
    /// Time (s) of the step to evaluate: the last step at or before it (default: the last).
    #[arg(long, conflicts_with = "phases")]
    at: Option<f64>,
    /// For an Exp 4 log: every measured grasp (the last step of `grasp` and of each
    /// `perturb<k>`) with its contacts, forces, GWS volume and ε, as a JSON list.
    #[arg(long)]
    phases: bool,
    /// JSON file with `center` [x,y,z], optional `torque_scale`, and `contacts`: a list of
    /// `{"position": [x,y,z], "normal": [x,y,z]}`, normals pointing into the object. One
    /// such object prints one pretty JSON result; a JSON array of them, or several (JSON
    /// lines), prints one compact JSON result per line, in file order.
    #[arg(long, conflicts_with_all = ["log", "at", "phases"])]
    contacts: Option<PathBuf>,
    /// Compute only this figure (with --contacts): `epsilon` skips the volume (and the
    /// complete hull it needs), printing the result without its `volume` key.
    #[arg(long, value_enum, requires = "contacts")]
    only: Option<Only>,
    /// Friction coefficient μ.
    #[arg(long, default_value_t = palpate::metrics::gws::DEFAULT_MU)]
    mu: f64,
    /// Edges of the linearised friction cones.
    #[arg(long, default_value_t = palpate::metrics::gws::DEFAULT_EDGES)]
    edges: usize,
    /// Torque scale ρ (m): torques are divided by it (default: for a log, the object's
    /// largest centre-to-surface distance; for a contacts file, its `torque_scale` or the
    /// largest centre-to-contact distance). Given here, it wins over the file's.
    #[arg(long)]
    torque_scale: Option<f64>,
    /// Where ε is measured from: `ferrari-canny`, the origin (0 without force closure;
    /// GraspIt!'s and Dex-Net's), or `simox`, the centroid of the hull's vertices (Simox
    /// GraspStudio's; it needs the complete hull). Volume and force closure are the same
    /// under both.
    #[arg(long, value_enum, default_value_t = ConventionArg::FerrariCanny)]
    convention: ConventionArg,
}

/// The values of `--convention` (and of `palpate experiment --gws-convention`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConventionArg {
    /// ε from the origin (Ferrari and Canny).
    FerrariCanny,
    /// ε from the centroid of the hull's vertices (Simox GraspStudio).
    Simox,
}

impl From<ConventionArg> for GwsConvention {
    fn from(c: ConventionArg) -> Self {
        match c {
            ConventionArg::FerrariCanny => GwsConvention::FerrariCanny,
            ConventionArg::Simox => GwsConvention::Simox,
        }
    }
}

/// What `--only` restricts the output to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Only {
    /// ε, force closure and ε's facet normal, without the volume.
    Epsilon,
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("result serialises")
}

/// Runs `palpate metrics`.
pub fn metrics(cmd: MetricsCommand) -> Result<(), CliError> {
    match cmd {
        MetricsCommand::Gws(a) => {
            let opts = GwsOptions {
                mu: a.mu,
                edges: a.edges,
                torque_scale: a.torque_scale,
                convention: a.convention.into(),
            };
            if let Some(file) = a.contacts {
                return contacts_file(&file, &opts, a.torque_scale, a.only);
            }
            let Some(log) = a.log else {
                return Err(CliError(
                    "give a log (palpate metrics gws LOG.mcap [--at T]) or --contacts FILE.json"
                        .into(),
                ));
            };
            if a.phases {
                let (ms, damage) =
                    grasp_measurements(&log, &opts).map_err(|e| CliError::from_err(&e))?;
                if let Some(d) = &damage {
                    eprintln!("warning: {d}");
                }
                if ms.is_empty() {
                    return Err(CliError(format!(
                        "{}: no finished grasp phase (--phases is for exp4a/exp4b logs)",
                        log.display()
                    )));
                }
                return print_line(&json(&ms));
            }
            if a.at.is_some_and(|t| !t.is_finite()) {
                return Err(CliError("--at must be a finite time in seconds".into()));
            }
            let r = gws_at(&log, a.at, &opts).map_err(|e| CliError::from_err(&e))?;
            if let Some(d) = &r.damage {
                eprintln!("warning: {d}");
            }
            if let Some(note) = &r.gws.note {
                eprintln!("note: {note}");
            }
            print_line(&json(&r))
        }
    }
}

/// `palpate metrics gws --contacts FILE`: one pretty result for a one-grasp file (the
/// original format), one compact JSON line per grasp otherwise.
fn contacts_file(
    file: &std::path::Path,
    opts: &GwsOptions,
    torque_scale: Option<f64>,
    only: Option<Only>,
) -> Result<(), CliError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| CliError(format!("cannot read {}: {e}", file.display())))?;
    let mut grasps = GraspFile::parse(&text).map_err(|e| {
        CliError(format!(
            "{}: {}",
            file.display(),
            palpate::error_chain::error_chain(&e)
        ))
    })?;
    if torque_scale.is_some() {
        // The command line wins over the file.
        for grasp in grasps.grasps_mut() {
            grasp.torque_scale = torque_scale;
        }
    }
    let single = matches!(grasps, GraspFile::Single(_));
    let mut out = String::new();
    for (index, grasp) in grasps.grasps().iter().enumerate() {
        let which = if single {
            String::new()
        } else {
            format!("grasp {index}: ")
        };
        let value = evaluate(grasp, opts, only).map_err(|e| {
            CliError(format!(
                "{}: {which}{}",
                file.display(),
                palpate::error_chain::error_chain(&e)
            ))
        })?;
        if let Some(note) = value.note() {
            eprintln!("note: {which}{note}");
        }
        if single {
            return print_line(&json(&value));
        }
        out.push_str(&serde_json::to_string(&value).expect("result serialises"));
        out.push('\n');
    }
    if out.is_empty() {
        // An empty array: no grasp, no line.
        return Ok(());
    }
    print_line(out.trim_end_matches('\n'))
}

/// The result of one grasp: everything, or ε only.
#[derive(serde::Serialize)]
#[serde(untagged)]
enum GraspOutput {
    All(GwsResult),
    Epsilon(GwsEpsilon),
}

impl GraspOutput {
    fn note(&self) -> Option<&str> {
        match self {
            GraspOutput::All(r) => r.note.as_deref(),
            GraspOutput::Epsilon(r) => r.note.as_deref(),
        }
    }
}

fn evaluate(
    grasp: &GraspContacts,
    opts: &GwsOptions,
    only: Option<Only>,
) -> Result<GraspOutput, GwsError> {
    Ok(match only {
        None => GraspOutput::All(grasp.evaluate(opts)?),
        Some(Only::Epsilon) => GraspOutput::Epsilon(grasp.evaluate_epsilon(opts)?),
    })
}
