//! Sweeps: any configuration option as one more axis of an experiment grid
//! (`--sweep control.contact_force=0.4,0.6,0.8`). Several axes make their cartesian
//! product; every cell of the grid is run at every point of it.
//!
//! A value is what `--set KEY=VALUE` accepts (a TOML value, or a bare word for a string).
//! Values are separated by commas outside brackets and quotes, so an array value is written
//! as it is in TOML: `--sweep 'exp1.elevations_deg=[20.0,51.6],[30.0,60.0]'`.
//!
//! The point of a run is part of its log's name (`…_control.contact_force=0.8_s0.mcap`),
//! of its row in the results tables and, through the log's options, of the dataset
//! catalog's columns ([`crate::dataset`]).
use std::collections::BTreeMap;
use std::str::FromStr;

use crate::scenario::{RunConfig, Scenario};

/// One axis: an option and the values it takes, in the order given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepAxis {
    /// Dotted option key (`control.contact_force`).
    pub key: String,
    /// The values, as written (trimmed).
    pub values: Vec<String>,
}

/// Why a sweep cannot be run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SweepError {
    /// Not `KEY=V1,V2,...`.
    #[error("--sweep `{text}`: expected KEY=V1,V2,... (e.g. control.contact_force=0.4,0.8)")]
    Syntax {
        /// What was given.
        text: String,
    },
    /// A value is empty (`a=1,,2`) or the brackets or quotes do not close.
    #[error("--sweep {key}: empty value or unbalanced brackets/quotes in `{values}`")]
    BadList {
        /// The key.
        key: String,
        /// The value list as given.
        values: String,
    },
    /// The same key on two `--sweep` flags, or on `--sweep` and `--set`.
    #[error("--sweep {key}: {detail}")]
    Duplicate {
        /// The key.
        key: String,
        /// Where else it appears.
        detail: String,
    },
    /// The option does not exist or does not take the value.
    #[error("--sweep {key}={value}: {message}")]
    BadValue {
        /// The key.
        key: String,
        /// The offending value.
        value: String,
        /// Why.
        message: String,
    },
    /// The option is already an axis of the experiment's grid.
    #[error("--sweep {key}: already an axis of the {scenario} grid")]
    GridAxis {
        /// The key.
        key: String,
        /// The experiment.
        scenario: String,
    },
    /// Two values of an axis configure the same run or give the same log name.
    #[error("--sweep {key}: values `{a}` and `{b}` {why}")]
    SameRun {
        /// The key.
        key: String,
        /// First value.
        a: String,
        /// Second value.
        b: String,
        /// Same configuration or same log name.
        why: &'static str,
    },
}

/// Splits `a,[b,c],"d,e"` at the commas outside brackets and quotes.
fn split_values(list: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    for ch in list.chars() {
        match (quote, ch) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(ch),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => {
                depth -= 1;
                if depth < 0 {
                    return None;
                }
            }
            (None, ',') if depth == 0 => {
                out.push(std::mem::take(&mut cur).trim().to_string());
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    if depth != 0 || quote.is_some() {
        return None;
    }
    out.push(cur.trim().to_string());
    (!out.iter().any(String::is_empty)).then_some(out)
}

impl FromStr for SweepAxis {
    type Err = SweepError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (key, list) = s.split_once('=').ok_or_else(|| SweepError::Syntax {
            text: s.to_string(),
        })?;
        let key = key.trim();
        if key.is_empty() || list.trim().is_empty() {
            return Err(SweepError::Syntax {
                text: s.to_string(),
            });
        }
        let values = split_values(list).ok_or_else(|| SweepError::BadList {
            key: key.to_string(),
            values: list.to_string(),
        })?;
        Ok(SweepAxis {
            key: key.to_string(),
            values,
        })
    }
}

/// A value as it appears in a log name: ASCII letters, digits and `.`, `+`, `-`, `_` are
/// kept, anything else becomes `_`.
pub fn name_safe(value: &str) -> String {
    value
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The point of a run: one `(key, value)` per axis, in the axes' order.
pub type SweepPoint = Vec<(String, String)>;

/// The point as a map sorted by key, as the tables show it.
pub fn point_map(point: &[(String, String)]) -> BTreeMap<String, String> {
    point.iter().cloned().collect()
}

/// The part of a log name for a point: `key=value` per axis joined by `_`; empty without
/// sweep.
pub fn point_tag(point: &[(String, String)]) -> String {
    point
        .iter()
        .map(|(k, v)| format!("{k}={}", name_safe(v)))
        .collect::<Vec<_>>()
        .join("_")
}

/// `config` with the point's settings applied.
pub fn apply_point(
    config: &RunConfig,
    point: &[(String, String)],
) -> Result<RunConfig, SweepError> {
    let mut cfg = config.clone();
    for (k, v) in point {
        cfg.set(k, v).map_err(|e| SweepError::BadValue {
            key: k.clone(),
            value: v.clone(),
            message: match e {
                crate::scenario::ConfigError::Set { message, .. } => message,
                other => other.to_string(),
            },
        })?;
    }
    Ok(cfg)
}

/// Checks the axes against the experiment's base configuration: every key exists and
/// takes every value, no key repeats (nor is one of `set_keys`, the `--set` keys), none is
/// an axis of the grid already, and no two values of an axis make the same run or the same
/// log name.
pub fn check_sweep(
    scenario: Scenario,
    base: &RunConfig,
    axes: &[SweepAxis],
    set_keys: &[String],
) -> Result<(), SweepError> {
    for (i, axis) in axes.iter().enumerate() {
        if axes[..i].iter().any(|a| a.key == axis.key) {
            return Err(SweepError::Duplicate {
                key: axis.key.clone(),
                detail: "given twice".into(),
            });
        }
        if set_keys.contains(&axis.key) {
            return Err(SweepError::Duplicate {
                key: axis.key.clone(),
                detail: "also given with --set".into(),
            });
        }
        if scenario == Scenario::Exp4a && axis.key == "exp4.configuration" {
            return Err(SweepError::GridAxis {
                key: axis.key.clone(),
                scenario: scenario.name().into(),
            });
        }
        let mut seen: Vec<(&str, RunConfig, String)> = Vec::new();
        for v in &axis.values {
            let cfg = apply_point(base, &[(axis.key.clone(), v.clone())])?;
            let tag = name_safe(v);
            for (other, other_cfg, other_tag) in &seen {
                let why = if *other_cfg == cfg {
                    "configure the same run"
                } else if *other_tag == tag {
                    "give the same log name"
                } else {
                    continue;
                };
                return Err(SweepError::SameRun {
                    key: axis.key.clone(),
                    a: other.to_string(),
                    b: v.clone(),
                    why,
                });
            }
            seen.push((v, cfg, tag));
        }
    }
    Ok(())
}

/// Every point of the axes' cartesian product, the last axis varying fastest; one empty
/// point without axes.
pub fn points(axes: &[SweepAxis]) -> Vec<SweepPoint> {
    let mut out: Vec<SweepPoint> = vec![Vec::new()];
    for axis in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                axis.values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push((axis.key.clone(), v.clone()));
                    q
                })
            })
            .collect();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_with_arrays_and_quotes() {
        let a: SweepAxis = "control.contact_force=0.4, 0.8".parse().unwrap();
        assert_eq!(a.key, "control.contact_force");
        assert_eq!(a.values, ["0.4", "0.8"]);
        let a: SweepAxis = "exp1.elevations_deg=[20.0,51.6],[30.0, 60.0]"
            .parse()
            .unwrap();
        assert_eq!(a.values, ["[20.0,51.6]", "[30.0, 60.0]"]);
        let a: SweepAxis = r#"x.y="a,b",c"#.parse().unwrap();
        assert_eq!(a.values, [r#""a,b""#, "c"]);
        for bad in ["novalue", "=1,2", "k="] {
            assert!(
                matches!(bad.parse::<SweepAxis>(), Err(SweepError::Syntax { .. })),
                "{bad}"
            );
        }
        for bad in ["k=1,,2", "k=[1,2", "k=1]", "k=\"a"] {
            assert!(
                matches!(bad.parse::<SweepAxis>(), Err(SweepError::BadList { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn points_are_the_cartesian_product_in_order() {
        let axes = [
            "a.x=1,2".parse::<SweepAxis>().unwrap(),
            "b.y=p,q,r".parse().unwrap(),
        ];
        let p = points(&axes);
        assert_eq!(p.len(), 6);
        assert_eq!(
            p[0],
            [("a.x".into(), "1".into()), ("b.y".into(), "p".into())]
        );
        assert_eq!(p[1][1].1, "q");
        assert_eq!(p[3][0].1, "2");
        assert_eq!(point_tag(&p[5]), "a.x=2_b.y=r");
        assert_eq!(points(&[]), vec![Vec::<(String, String)>::new()]);
        assert_eq!(name_safe("[1.5, -2]"), "_1.5__-2_");
    }

    #[test]
    fn bad_sweeps_are_named() {
        let base = RunConfig::preset("exp2");
        let check = |s: &str| {
            let axes: Vec<SweepAxis> = s.split(';').map(|a| a.parse().unwrap()).collect();
            check_sweep(Scenario::Exp2, &base, &axes, &["skin.sensor".to_string()])
        };
        assert!(check("control.contact_force=0.4,0.8").is_ok());
        let e = check("control.contact_forc=0.4").unwrap_err();
        assert!(matches!(&e, SweepError::BadValue { key, .. } if key == "control.contact_forc"));
        let e = check("control.contact_force=0.4,fast").unwrap_err();
        assert!(
            matches!(&e, SweepError::BadValue { value, .. } if value == "fast"),
            "{e}"
        );
        assert!(matches!(
            check("control.contact_force=0.8,0.80").unwrap_err(),
            SweepError::SameRun {
                why: "configure the same run",
                ..
            }
        ));
        assert!(matches!(
            check("control.contact_force=0.4;control.contact_force=0.8").unwrap_err(),
            SweepError::Duplicate { .. }
        ));
        assert!(matches!(
            check("skin.sensor=perfect,tekscan").unwrap_err(),
            SweepError::Duplicate { .. }
        ));
        let axes = ["exp4.configuration=0,1".parse().unwrap()];
        assert!(matches!(
            check_sweep(Scenario::Exp4a, &RunConfig::preset("exp4a"), &axes, &[]),
            Err(SweepError::GridAxis { .. })
        ));
    }
}
