//! The exit status scripts can rely on: each command marks an error with what kind of failure it
//! is where it knows, and the binary's edge maps the kind to a code and prints the message once.
//!
//! | code | meaning |
//! | --- | --- |
//! | 0 | success (also when a reader closes standard output early, `tprf ... \| head`) |
//! | 1 | input error: a file that cannot be read or written, a bad value, a scene or sensor that does not fit; anything not listed below |
//! | 2 | usage error: the command line does not parse (clap's own code, kept) |
//! | 3 | verification failed: `replay` found data that does not match `capture.json`, or `stability` found a failing case |
//! | 4 | device fault: an instrument could not be reached, or failed or vanished mid-command |
//! | 5 | incomplete capture: `replay` verified a capture that stopped early or holds no shots (`--accept-incomplete` accepts it) |
//! | 130 | interrupted by Ctrl-C (SIGINT) or a termination signal (SIGTERM, SIGHUP), after keeping what was finished |

use std::fmt;

/// What kind of failure an error is, for the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    Input,
    Verification,
    Device,
    Incomplete,
    Interrupted,
}

impl Failure {
    pub fn code(self) -> u8 {
        match self {
            Failure::Input => 1,
            Failure::Verification => 3,
            Failure::Device => 4,
            Failure::Incomplete => 5,
            Failure::Interrupted => 130,
        }
    }
}

/// An error with its failure kind. It reads as the error it wraps: the kind only picks the code.
#[derive(Debug)]
pub struct Marked {
    kind: Failure,
    error: anyhow::Error,
}

impl fmt::Display for Marked {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.error, f)
    }
}

impl std::error::Error for Marked {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.error.source()
    }
}

/// Mark a result's error with its failure kind: `connect(..).fail_as(Failure::Device)?`.
pub trait FailAs<T> {
    fn fail_as(self, kind: Failure) -> anyhow::Result<T>;
}

impl<T, E: Into<anyhow::Error>> FailAs<T> for Result<T, E> {
    fn fail_as(self, kind: Failure) -> anyhow::Result<T> {
        self.map_err(|e| mark(e.into(), kind))
    }
}

/// `error` marked with `kind`.
pub fn mark(error: anyhow::Error, kind: Failure) -> anyhow::Error {
    anyhow::Error::new(Marked { kind, error })
}

/// The kind of the outermost mark in the chain; unmarked errors are input errors.
pub fn kind_of(err: &anyhow::Error) -> Failure {
    err.chain()
        .find_map(|e| e.downcast_ref::<Marked>())
        .map_or(Failure::Input, |m| m.kind)
}

/// The error and its causes on one line, `outer: cause: cause`, leaving out a cause whose text
/// the line already ends with: many error types write their source into their own message
/// (`"{file}: cannot read: {source}"`) and also return it as `source()`, which anyhow's `{:#}`
/// would print a second time.
pub fn message(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.is_empty() {
            line = text;
        } else if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[derive(Debug, thiserror::Error)]
    #[error("{file}: cannot read: {source}")]
    struct ReadFailed {
        file: String,
        source: std::io::Error,
    }

    fn not_found() -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")
    }

    #[test]
    fn a_source_already_in_the_message_is_printed_once() {
        let err = anyhow::Error::new(ReadFailed {
            file: "x.json".into(),
            source: not_found(),
        });
        // What anyhow's alternate form prints: the cause twice.
        assert_eq!(
            format!("{err:#}"),
            "x.json: cannot read: no such file: no such file"
        );
        assert_eq!(message(&err), "x.json: cannot read: no such file");
        // A cause the message does not contain is kept, under the context.
        let err = Err::<(), _>(not_found())
            .context("out.csv: cannot create the output file")
            .unwrap_err();
        assert_eq!(
            message(&err),
            "out.csv: cannot create the output file: no such file"
        );
    }

    #[test]
    fn the_outermost_mark_picks_the_code_and_the_text_is_unchanged() {
        let inner: anyhow::Result<()> = Err(not_found()).fail_as(Failure::Device);
        let err = inner.context("shot 3").unwrap_err();
        assert_eq!(kind_of(&err), Failure::Device);
        assert_eq!(message(&err), "shot 3: no such file");
        let remarked = mark(err, Failure::Interrupted);
        assert_eq!(kind_of(&remarked), Failure::Interrupted);
        assert_eq!(kind_of(&anyhow::anyhow!("plain")), Failure::Input);
        let codes = [
            Failure::Input,
            Failure::Verification,
            Failure::Device,
            Failure::Incomplete,
            Failure::Interrupted,
        ]
        .map(Failure::code);
        assert_eq!(codes, [1, 3, 4, 5, 130]);
        // 2 stays clap's, for a command line that does not parse.
        assert!(!codes.contains(&2));
    }
}
