//! SLURM batch scripts of a sharded `palpate experiment`: a job array whose task `K` of
//! `N` runs `palpate experiment … --shard K/N`, and a collect job, submitted with
//! `--dependency=afterok:<array>`, that runs `palpate experiment … --collect` once every
//! task succeeded. SLURM does the distribution; palpate does one shard per task and the
//! merge at the end.
//!
//! [`BatchJob::scripts`] only writes text; [`submit`] is the one function that runs
//! anything (`sbatch --parsable`).
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Why the scripts cannot be written or submitted.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// An option that SLURM would reject or that would break the script.
    #[error("invalid SLURM option --{option} `{value}`: {why}")]
    Option {
        /// The option.
        option: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        why: &'static str,
    },
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// `sbatch` could not be started.
    #[error("cannot run sbatch (is SLURM installed and on PATH?): {0}")]
    NoSbatch(std::io::Error),
    /// `sbatch` refused the job.
    #[error("sbatch {script} failed ({status}): {stderr}")]
    Rejected {
        /// The script.
        script: String,
        /// Its exit status.
        status: String,
        /// What sbatch said.
        stderr: String,
    },
    /// `sbatch --parsable` printed no job id.
    #[error("sbatch {script} printed no job id: `{stdout}`")]
    NoJobId {
        /// The script.
        script: String,
        /// What it printed.
        stdout: String,
    },
}

/// The SLURM resources of the jobs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmOptions {
    /// Partition (`--partition`); default: the cluster's default partition.
    pub partition: Option<String>,
    /// Time limit of each task and of the collect job (`--time`, SLURM's formats such as
    /// `30`, `1:00:00`, `2-00:00:00`); default: the partition's.
    pub time: Option<String>,
    /// CPUs per task (`--cpus-per-task`), also the task's parallel runs (`--jobs`);
    /// default 1.
    pub cpus_per_task: usize,
    /// At most this many tasks at once (`--array=0-(N-1)%L`); default: no limit.
    pub array_limit: Option<usize>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self {
            partition: None,
            time: None,
            cpus_per_task: 1,
            array_limit: None,
        }
    }
}

impl SlurmOptions {
    /// Checks the values before they go into `#SBATCH` lines.
    pub fn validate(&self) -> Result<(), SlurmError> {
        if let Some(p) = &self.partition {
            let ok = !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ','));
            if !ok {
                return Err(SlurmError::Option {
                    option: "partition",
                    value: p.clone(),
                    why: "partition names are letters, digits, `_`, `-`, `.` (`,` between several)",
                });
            }
        }
        if let Some(t) = &self.time {
            let words = ["UNLIMITED", "INFINITE", "unlimited", "infinite"];
            let ok = words.contains(&t.as_str())
                || (!t.is_empty()
                    && t.starts_with(|c: char| c.is_ascii_digit())
                    && t.chars()
                        .all(|c| c.is_ascii_digit() || c == ':' || c == '-')
                    && t.matches('-').count() <= 1
                    && t.matches(':').count() <= 2);
            if !ok {
                return Err(SlurmError::Option {
                    option: "time",
                    value: t.clone(),
                    why: "expected minutes, MM:SS, HH:MM:SS, D-HH[:MM[:SS]] or UNLIMITED",
                });
            }
        }
        if self.cpus_per_task == 0 {
            return Err(SlurmError::Option {
                option: "cpus-per-task",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        if self.array_limit == Some(0) {
            return Err(SlurmError::Option {
                option: "array-limit",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// A sharded experiment as SLURM jobs.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchJob {
    /// Job name (`--job-name`); the collect job adds `-collect`.
    pub name: String,
    /// The palpate executable the tasks run (an absolute path on the cluster's shared file
    /// system).
    pub program: PathBuf,
    /// The arguments of `palpate` that make the grid, `experiment E --out-dir D …`,
    /// without `--shard`, `--jobs` and `--collect` (the scripts add them).
    pub args: Vec<String>,
    /// The experiment's output folder (absolute); the scripts go to `D/slurm/`, SLURM's
    /// output files to `D/slurm/logs/`.
    pub out_dir: PathBuf,
    /// Number of array tasks, one shard each.
    pub shards: usize,
    /// Runs in the grid (for the scripts' comment).
    pub runs: usize,
    /// Resources.
    pub slurm: SlurmOptions,
}

/// The text of the two batch scripts and of a shell script that submits both.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchScripts {
    /// The job array (`array.sbatch`).
    pub array: String,
    /// The collect job (`collect.sbatch`).
    pub collect: String,
    /// `submit.sh`: submits the array, then the collect job with its dependency.
    pub submit: String,
}

/// Where [`BatchJob::write`] put the scripts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptPaths {
    /// `D/slurm/array.sbatch`.
    pub array: PathBuf,
    /// `D/slurm/collect.sbatch`.
    pub collect: PathBuf,
    /// `D/slurm/submit.sh`.
    pub submit: PathBuf,
}

/// `s` quoted for a POSIX shell: as is when it is only safe characters, else in single
/// quotes (an inner `'` becomes `'\''`).
pub fn shell_quote(s: &str) -> String {
    let safe = !s.is_empty()
        && s.chars().all(|c| {
            c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/' | ':' | '=' | ',' | '+')
        });
    if safe {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn command_line(program: &Path, args: &[String]) -> String {
    std::iter::once(program.display().to_string())
        .chain(args.iter().cloned())
        .map(|a| shell_quote(&a))
        .collect::<Vec<_>>()
        .join(" ")
}

impl BatchJob {
    /// The folder of the scripts, `D/slurm`.
    pub fn dir(&self) -> PathBuf {
        self.out_dir.join("slurm")
    }

    fn header(&self, s: &mut String, name: &str, output: &str) {
        let _ = writeln!(s, "#SBATCH --job-name={}", shell_quote(name));
        let _ = writeln!(s, "#SBATCH --cpus-per-task={}", self.slurm.cpus_per_task);
        if let Some(p) = &self.slurm.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &self.slurm.time {
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        let out = self.dir().join("logs").join(output);
        // SLURM reads #SBATCH lines without a shell: no quotes; the path is checked in
        // `write` to hold no white space.
        let _ = writeln!(s, "#SBATCH --output={}", out.display());
    }

    /// The scripts' text.
    pub fn scripts(&self) -> BatchScripts {
        let n = self.shards.max(1);
        let mut array = String::from("#!/bin/bash\n");
        let _ = writeln!(
            array,
            "# Written by palpate {}: {} runs of `palpate {}` in {n} shards, one per array task.",
            crate::VERSION,
            self.runs,
            self.args.join(" ")
        );
        self.header(&mut array, &self.name, "%x_%A_%a.out");
        let range = match self.slurm.array_limit {
            Some(l) => format!("0-{}%{l}", n - 1),
            None => format!("0-{}", n - 1),
        };
        let _ = writeln!(array, "#SBATCH --array={range}");
        array.push_str("set -euo pipefail\n");
        let _ = writeln!(
            array,
            "# Task K runs shard K of {n}: the whole array's $SLURM_ARRAY_TASK_COUNT, written out so\n\
             # that resubmitting some tasks (sbatch --array=3,7 array.sbatch) keeps N = {n}."
        );
        let mut shard_args = self.args.clone();
        shard_args.extend([
            "--jobs".to_string(),
            self.slurm.cpus_per_task.to_string(),
            "--quiet".to_string(),
        ]);
        let _ = writeln!(
            array,
            "exec {} --shard \"$SLURM_ARRAY_TASK_ID/{n}\"",
            command_line(&self.program, &shard_args)
        );

        let mut collect = String::from("#!/bin/bash\n");
        let _ = writeln!(
            collect,
            "# Written by palpate {}: the tables and figures of the {n} shards, once every task of\n\
             # the array succeeded (submitted with --dependency=afterok:<array job>).",
            crate::VERSION
        );
        self.header(&mut collect, &format!("{}-collect", self.name), "%x_%j.out");
        collect.push_str("#SBATCH --kill-on-invalid-dep=yes\nset -euo pipefail\n");
        let mut collect_args = self.args.clone();
        collect_args.extend([
            "--collect".to_string(),
            "--jobs".to_string(),
            self.slurm.cpus_per_task.to_string(),
            "--quiet".to_string(),
        ]);
        let _ = writeln!(
            collect,
            "exec {}",
            command_line(&self.program, &collect_args)
        );

        let submit = format!(
            "#!/bin/sh\n\
             # Submits the array, then the collect job once every task succeeded.\n\
             set -eu\n\
             cd \"$(dirname \"$0\")\"\n\
             array=$(sbatch --parsable array.sbatch)\n\
             array=${{array%%;*}}\n\
             collect=$(sbatch --parsable --dependency=afterok:\"$array\" collect.sbatch)\n\
             collect=${{collect%%;*}}\n\
             echo \"array job $array ({n} tasks), collect job $collect\"\n"
        );
        BatchScripts {
            array,
            collect,
            submit,
        }
    }

    /// Writes the scripts into [`Self::dir`] (and creates `logs/` for SLURM's output).
    pub fn write(&self) -> Result<ScriptPaths, SlurmError> {
        self.slurm.validate()?;
        let dir = self.dir();
        if dir.display().to_string().chars().any(char::is_whitespace) {
            return Err(SlurmError::Option {
                option: "out-dir",
                value: self.out_dir.display().to_string(),
                why: "SLURM's #SBATCH --output cannot take a path with white space",
            });
        }
        let logs = dir.join("logs");
        std::fs::create_dir_all(&logs).map_err(|source| SlurmError::Write {
            path: logs.clone(),
            source,
        })?;
        let s = self.scripts();
        let paths = ScriptPaths {
            array: dir.join("array.sbatch"),
            collect: dir.join("collect.sbatch"),
            submit: dir.join("submit.sh"),
        };
        for (path, text) in [
            (&paths.array, &s.array),
            (&paths.collect, &s.collect),
            (&paths.submit, &s.submit),
        ] {
            std::fs::write(path, text).map_err(|source| SlurmError::Write {
                path: path.clone(),
                source,
            })?;
            set_executable(path)?;
        }
        Ok(paths)
    }
}

#[cfg(unix)]
fn set_executable(path: &Path) -> Result<(), SlurmError> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).map_err(|source| {
        SlurmError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}

#[cfg(not(unix))]
fn set_executable(_: &Path) -> Result<(), SlurmError> {
    Ok(())
}

/// The job id in `sbatch --parsable`'s output (`123` or `123;cluster`).
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

fn sbatch(args: &[&str], script: &Path) -> Result<String, SlurmError> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(SlurmError::NoSbatch)?;
    let name = script.display().to_string();
    if !out.status.success() {
        return Err(SlurmError::Rejected {
            script: name,
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr)
                .trim()
                .replace('\n', "; "),
        });
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    parse_job_id(&stdout).ok_or_else(|| SlurmError::NoJobId {
        script: name,
        stdout: stdout.trim().to_string(),
    })
}

/// The ids of the submitted jobs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    /// The job array.
    pub array: String,
    /// The collect job.
    pub collect: String,
}

/// Submits the array, then the collect job with `--dependency=afterok:<array>`.
pub fn submit(paths: &ScriptPaths) -> Result<Submitted, SlurmError> {
    let array = sbatch(&[], &paths.array)?;
    let collect = sbatch(&[&format!("--dependency=afterok:{array}")], &paths.collect)?;
    Ok(Submitted { array, collect })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> BatchJob {
        BatchJob {
            name: "palpate-exp2".into(),
            program: "/opt/palpate".into(),
            args: vec![
                "experiment".into(),
                "exp2".into(),
                "--out-dir".into(),
                "/data/out".into(),
                "--set".into(),
                "skin.sensor=tekscan".into(),
                "--sweep".into(),
                "exp1.elevations_deg=[20.0, 51.6],[30.0,60.0]".into(),
            ],
            out_dir: "/data/out".into(),
            shards: 6,
            runs: 12,
            slurm: SlurmOptions {
                partition: Some("gpu".into()),
                time: Some("1:00:00".into()),
                cpus_per_task: 2,
                array_limit: Some(3),
            },
        }
    }

    #[test]
    fn scripts_hold_the_array_the_shard_and_the_collect_step() {
        let s = job().scripts();
        assert!(s.array.contains("#SBATCH --array=0-5%3\n"), "{}", s.array);
        assert!(s.array.contains("#SBATCH --partition=gpu\n"));
        assert!(s.array.contains("#SBATCH --time=1:00:00\n"));
        assert!(s.array.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(s
            .array
            .contains("#SBATCH --output=/data/out/slurm/logs/%x_%A_%a.out\n"));
        assert!(s.array.contains(
            "exec /opt/palpate experiment exp2 --out-dir /data/out --set skin.sensor=tekscan \
             --sweep 'exp1.elevations_deg=[20.0, 51.6],[30.0,60.0]' --jobs 2 --quiet \
             --shard \"$SLURM_ARRAY_TASK_ID/6\"\n"
        ));
        assert!(s.collect.contains("--collect --jobs 2 --quiet\n"));
        assert!(s
            .collect
            .contains("#SBATCH --job-name=palpate-exp2-collect\n"));
        assert!(s.collect.contains("#SBATCH --kill-on-invalid-dep=yes\n"));
        assert!(!s.collect.contains("--array"));
        assert!(s
            .submit
            .contains("--dependency=afterok:\"$array\" collect.sbatch"));
        let mut no_limit = job();
        no_limit.slurm.array_limit = None;
        assert!(no_limit.scripts().array.contains("#SBATCH --array=0-5\n"));
    }

    #[test]
    fn quoting_and_job_ids() {
        assert_eq!(shell_quote("exp2"), "exp2");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
        assert_eq!(parse_job_id("1234\n").as_deref(), Some("1234"));
        assert_eq!(parse_job_id("1234;cluster\n").as_deref(), Some("1234"));
        assert_eq!(parse_job_id("Submitted batch job 1"), None);
        assert_eq!(parse_job_id(""), None);
    }

    #[test]
    fn bad_options_are_named() {
        let bad = |f: fn(&mut SlurmOptions)| {
            let mut o = SlurmOptions::default();
            f(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert!(bad(|o| o.partition = Some("a b".into())).contains("--partition"));
        assert!(bad(|o| o.time = Some("1h".into())).contains("--time `1h`"));
        assert!(bad(|o| o.time = Some("1:2:3:4".into())).contains("--time"));
        assert!(bad(|o| o.cpus_per_task = 0).contains("--cpus-per-task"));
        assert!(bad(|o| o.array_limit = Some(0)).contains("--array-limit"));
        let ok = SlurmOptions {
            time: Some("2-00:00:00".into()),
            ..SlurmOptions::default()
        };
        assert!(ok.validate().is_ok());
    }
}
