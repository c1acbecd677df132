//! JSON Schemas (draft 2020-12) of palpate's JSON records (header, footer, per-step stats),
//! stored in the log with each channel so that generic MCAP tools and Foxglove can show the
//! fields. The binary channels' schemas are in [`super::proto`].
//!
//! They are built here field by field from [`super::frame`]; a test checks that their property
//! names are exactly the keys `serde` writes, so a field added to a record without its schema
//! fails the build's tests. Floats are `number` or `null` (`null` encodes a non-finite value).
use serde_json::{json, Value};

fn num(description: &str) -> Value {
    json!({ "type": ["number", "null"], "description": description })
}

fn uint(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}

fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}

fn fixed(n: usize, description: &str) -> Value {
    json!({
        "type": "array",
        "items": { "type": ["number", "null"] },
        "minItems": n,
        "maxItems": n,
        "description": description,
    })
}

/// An object schema whose properties are all required and no others allowed.
fn object(title: &str, description: &str, properties: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = properties.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

fn root(mut schema: Value) -> Value {
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    schema
}

/// Schema of [`super::RunHeader`].
pub fn run_header() -> Value {
    root(object(
        "palpate.RunHeader",
        "Written once per file: what produced the run and how to reproduce it",
        vec![
            ("program", string("Program name")),
            ("version", string("Program version")),
            ("scenario", string("Scenario name, or `hardware`")),
            ("controller", string("Hand controller name")),
            ("hand", string("Hand variant name")),
            ("object", string("Object name")),
            ("seed", uint("Seed of the scenario's randomness")),
            ("dt", num("Control period (s)")),
            ("duration", num("Requested duration (s)")),
            (
                "options_toml",
                string("Controller and scenario options as TOML"),
            ),
            ("robot_json", string("The robot's structure as JSON")),
            (
                "model_xml",
                string("MJCF of the simulated world (empty for hardware)"),
            ),
            (
                "task_json",
                string("The scenario's task as JSON (desired links, waypoints)"),
            ),
            ("object_pos", fixed(3, "Object position in the world (m)")),
            ("object_quat", fixed(4, "Object orientation (w, x, y, z)")),
            (
                "log_format",
                uint("Version of the log format (2: binary step channels)"),
            ),
        ],
    ))
}

/// Schema of [`super::RunFooter`].
pub fn run_footer() -> Value {
    root(object(
        "palpate.RunFooter",
        "Written once after the last step: how the run ended (absent if it was killed)",
        vec![
            ("steps", uint("Control steps run")),
            ("sim_time_s", num("Simulated time covered (s)")),
            ("wall_time_s", num("Wall-clock time of the run (s)")),
            ("warnings", uint("Simulator warnings raised during the run")),
            (
                "completed",
                boolean("Whether the run reached its requested end"),
            ),
        ],
    ))
}

/// Schema of [`super::StepRow`] on [`super::topic::STATS`].
pub fn step_stats() -> Value {
    root(object(
        "palpate.StepStats",
        "One control step's contacts and forces, for plots",
        vec![
            ("step", uint("Step index")),
            ("t", num("Time (s)")),
            ("phase", string("Phase of the scenario")),
            ("contacts", uint("Contacts the skin senses this step")),
            ("desired_contacts", uint("Contacts on desired links (C∩D)")),
            (
                "undesired_contacts",
                uint("Contacts on undesired links (C\\D)"),
            ),
            (
                "max_force",
                num("Largest contact force (N); null without contact"),
            ),
            (
                "avg_force",
                num("Mean contact force (N); null without contact"),
            ),
            (
                "undesired_force_max",
                num("Largest undesired contact force (N); null without one"),
            ),
        ],
    ))
}

#[cfg(test)]
mod tests {
    use super::super::frame::{ContactRecord, RunFooter, StepFrame};
    use super::*;

    fn keys(v: &Value) -> Vec<String> {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    }

    fn schema_keys(s: &Value) -> Vec<String> {
        keys(&s["properties"])
    }

    #[test]
    fn schemas_name_exactly_the_serialized_fields() {
        let mut step = StepFrame::default();
        step.contacts.push(ContactRecord::default());
        let mut h = serde_json::to_value(super::super::frame::RunHeader::default()).unwrap();
        // The writer adds the format version to the header's fields.
        h["log_format"] = json!(super::super::topic::LOG_FORMAT);
        assert_eq!(keys(&h), schema_keys(&run_header()));
        let f = serde_json::to_value(RunFooter {
            steps: 0,
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            warnings: 0,
            completed: true,
        })
        .unwrap();
        assert_eq!(keys(&f), schema_keys(&run_footer()));
        let stats = serde_json::to_value(crate::log::StepRow::of(&step)).unwrap();
        assert_eq!(keys(&stats), schema_keys(&step_stats()));
    }
}
