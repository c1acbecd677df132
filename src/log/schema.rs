//! JSON Schemas (draft 2020-12) of palpate's own records, stored in the log with each channel
//! so that generic MCAP tools and Foxglove can show the fields.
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

fn nums(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": ["number", "null"] }, "description": description })
}

fn uints(description: &str) -> Value {
    json!({ "type": "array", "items": { "type": "integer", "minimum": 0 }, "description": description })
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
        ],
    ))
}

fn contact_record() -> Value {
    object(
        "palpate.ContactRecord",
        "One tactile contact as sensed by the skin",
        vec![
            ("link", uint("Index into the robot's link list")),
            ("link_name", string("Link (MuJoCo body) name")),
            ("pos", fixed(3, "Contact position in the world frame (m)")),
            (
                "normal",
                fixed(3, "Unit normal from the link into the environment"),
            ),
            ("force", num("Normal force (N), or the sensor's signal")),
            (
                "desired",
                boolean("Whether the link hosts a desired contact point"),
            ),
        ],
    )
}

fn desired_point_record() -> Value {
    object(
        "palpate.DesiredPointRecord",
        "A desired contact point not yet in contact, with its impedance reference",
        vec![
            ("link", uint("Index into the robot's link list")),
            ("pos", fixed(3, "Current position (m)")),
            ("reference", fixed(3, "Reference position (m)")),
            ("velocity", fixed(3, "Desired velocity (m/s)")),
        ],
    )
}

/// Schema of [`super::StepFrame`].
pub fn step_frame() -> Value {
    root(object(
        "palpate.StepFrame",
        "Everything that happened in one control step",
        vec![
            ("step", uint("Step index from the start of the run")),
            ("t", num("Time (s)")),
            ("q", nums("Joint positions (rad)")),
            ("qd", nums("Joint velocities (rad/s)")),
            ("tau", nums("Commanded joint torques (N m)")),
            ("tau_c", nums("Contact force task torques")),
            ("tau_d", nums("Desired-contact impedance torques")),
            ("tau_r", nums("Rest-posture PD torques")),
            ("tau_e", nums("Exploration task torques")),
            (
                "tau_null",
                nums("Lower-priority torques after null-space projection"),
            ),
            ("tau_limits", nums("Joint-limit avoidance torques")),
            ("tau_bias", nums("Gravity and Coriolis compensation")),
            (
                "contacts",
                json!({ "type": "array", "items": contact_record(), "description": "Tactile contacts" }),
            ),
            ("c_and_d", uints("Desired links in contact")),
            ("c_minus_d", uints("Undesired contacts")),
            ("d_minus_c", uints("Desired links not in contact")),
            (
                "blocking",
                uints("Undesired contacts put into the top-priority task"),
            ),
            ("k", uints("Joint indices in K")),
            (
                "desired_points",
                json!({ "type": "array", "items": desired_point_record(), "description": "Desired points not in contact" }),
            ),
            ("ee_pos", fixed(3, "End-effector position (m)")),
            ("ee_quat", fixed(4, "End-effector orientation (w, x, y, z)")),
            ("ee_ref_pos", fixed(3, "Exploration reference position (m)")),
            (
                "ee_ref_quat",
                fixed(4, "Exploration reference orientation (w, x, y, z)"),
            ),
            (
                "median_normal",
                fixed(3, "Median contact normal (zero when unknown)"),
            ),
            (
                "waypoint",
                uint("Index of the exploration waypoint being tracked"),
            ),
            ("phase", string("Phase of the higher-level controller")),
            ("object_pos", fixed(3, "Object position in the world (m)")),
            ("object_quat", fixed(4, "Object orientation (w, x, y, z)")),
        ],
    ))
}

/// Schema of [`super::DynamicsFrame`].
pub fn dynamics_frame() -> Value {
    let rows = |d: &str| json!({ "type": "array", "items": { "type": "array", "items": { "type": ["number", "null"] } }, "description": d });
    root(object(
        "palpate.DynamicsFrame",
        "Per-step dynamics for offline verification of the null-space property (row-major)",
        vec![
            ("step", uint("Step index")),
            ("t", num("Time (s)")),
            ("n", uint("Number of dofs N")),
            (
                "mass",
                nums("Joint-space inertia matrix (N x N, row-major)"),
            ),
            (
                "j_c_and_d",
                rows("Contact Jacobian rows of the desired contacts"),
            ),
            (
                "j_c_minus_d",
                rows("Contact Jacobian rows of the undesired contacts"),
            ),
            ("tau0", nums("Lower-priority torques before projection")),
            ("n_tau0", nums("Lower-priority torques after projection")),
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

/// Schema of [`crate::metrics::StepRow`] on [`super::topic::STATS`].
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

/// Schema of [`super::ReplayFrame`].
pub fn replay_frame() -> Value {
    root(object(
        "palpate.ReplayFrame",
        "One step of a replay: the logged and the replayed torques",
        vec![
            ("step", uint("Step index")),
            ("t", num("Time (s)")),
            ("tau_logged", nums("Torques of the original log (N·m)")),
            (
                "tau_replayed",
                nums("Torques of the replayed controller (N·m)"),
            ),
            ("tau_diff", nums("tau_replayed - tau_logged (N·m)")),
        ],
    ))
}

#[cfg(test)]
mod tests {
    use super::super::frame::{
        ContactRecord, DesiredPointRecord, DynamicsFrame, ReplayFrame, RunFooter, StepFrame,
    };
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
        step.contacts.push(ContactRecord {
            link: 0,
            link_name: String::new(),
            pos: [0.0; 3],
            normal: [0.0; 3],
            force: 0.0,
            desired: false,
        });
        step.desired_points.push(DesiredPointRecord {
            link: 0,
            pos: [0.0; 3],
            reference: [0.0; 3],
            velocity: [0.0; 3],
        });
        let v = serde_json::to_value(&step).unwrap();
        let s = step_frame();
        assert_eq!(keys(&v), schema_keys(&s));
        assert_eq!(
            keys(&v["contacts"][0]),
            schema_keys(&s["properties"]["contacts"]["items"])
        );
        assert_eq!(
            keys(&v["desired_points"][0]),
            schema_keys(&s["properties"]["desired_points"]["items"])
        );
        let d = serde_json::to_value(DynamicsFrame::default()).unwrap();
        assert_eq!(keys(&d), schema_keys(&dynamics_frame()));
        let h = serde_json::to_value(super::super::frame::RunHeader {
            program: String::new(),
            version: String::new(),
            scenario: String::new(),
            controller: String::new(),
            hand: String::new(),
            object: String::new(),
            seed: 0,
            dt: 0.0,
            duration: 0.0,
            options_toml: String::new(),
            robot_json: String::new(),
            model_xml: String::new(),
            task_json: String::new(),
            object_pos: [0.0; 3],
            object_quat: [0.0; 4],
        })
        .unwrap();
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
        let r = serde_json::to_value(ReplayFrame::default()).unwrap();
        assert_eq!(keys(&r), schema_keys(&replay_frame()));
        let stats = serde_json::to_value(crate::metrics::StepRow::of(&step)).unwrap();
        assert_eq!(keys(&stats), schema_keys(&step_stats()));
        let log = serde_json::to_value(super::super::foxglove::Log {
            timestamp: super::super::foxglove::Time::from_nanos(1_500_000_000),
            level: super::super::foxglove::LogLevel::Warning,
            message: String::new(),
            name: String::new(),
            file: String::new(),
            line: 0,
        })
        .unwrap();
        assert_eq!(
            keys(&log),
            schema_keys(&super::super::foxglove::log_schema())
        );
        assert_eq!(log["level"], 3);
        assert_eq!(log["timestamp"]["sec"], 1);
        assert_eq!(log["timestamp"]["nsec"], 500_000_000);
    }
}
