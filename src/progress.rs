//! The progress bar of a long loop (a run, a replay, an experiment grid): one style for all,
//! hidden when not asked for (tests, `--quiet`, output that is not a terminal).
use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` `unit`s (`steps`, `cycles`, `runs`) labelled `message`, or a hidden one
/// when `show` is false.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: valid template"
)]
pub fn bar(show: bool, len: u64, unit: &str, message: impl Into<String>) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}})"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    b.set_message(message.into());
    b
}
