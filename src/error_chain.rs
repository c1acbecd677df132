//! [`error_chain`]: an error and its causes on one line, for reports and JSON fields.
//!
//! It sits at the bottom of the crate, importing nothing of it, so that any module can
//! print an error this way (it is also `palpate::error_chain::error_chain`, where it was first).

/// An error with its chain of causes on one line: its message, then each cause's message
/// that is not already part of the text, joined by `: `.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let m = s.to_string();
        if !msg.contains(&m) {
            msg.push_str(": ");
            msg.push_str(&m);
        }
        src = s.source();
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::error_chain;

    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Outer(#[source] Inner);

    #[derive(Debug, thiserror::Error)]
    #[error("inner")]
    struct Inner;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: inner")]
    struct Repeats(#[source] Inner);

    #[test]
    fn joins_the_causes_and_skips_those_already_in_the_text() {
        assert_eq!(error_chain(&Inner), "inner");
        assert_eq!(error_chain(&Outer(Inner)), "outer: inner");
        assert_eq!(error_chain(&Repeats(Inner)), "outer: inner");
    }
}
