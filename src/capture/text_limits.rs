//! Limits on the text a capture's files claim, checked before anything else reads them: every
//! string and name in `capture.json` (whatever its kind and field), every SHA-256 field's form,
//! and the length of each line in a frame's or gap's raw source lines. A bundle edited by hand to
//! hold a 10 MB "raw line" or name is refused with the file and the field, instead of being
//! carried through every reader, report and error message.

use serde_json::Value;

/// The longest text field of a manifest (an identity field, a unit, a time stamp, a resource, a
/// parameter's name, a gap's problem).
pub(super) const MAX_TEXT_BYTES: usize = 4096;
/// The longest preamble: an instrument's is a few hundred bytes, an imported source's channel
/// description a few kilobytes.
pub(super) const MAX_PREAMBLE_BYTES: usize = 64 << 10;
/// The longest line of a raw source file: what the TMF882x text stream's reader keeps of a line
/// ([`crate::import::ams_text::MAX_LINE_BYTES`]); the rig's refused bytes are 64 hex digits a line.
pub(super) const MAX_RAW_LINE_BYTES: usize = crate::import::ams_text::MAX_LINE_BYTES;

/// How many bytes of an over-long value an error quotes.
const QUOTED_BYTES: usize = 40;

/// Refuse a manifest (parsed as JSON) holding a string or an object key longer than its limit,
/// or a `*sha256` field that is neither empty nor 64 lower-case hex digits; the message names the field by its
/// path (`frames[2].source_position`).
pub(super) fn check_manifest_text(manifest: &Value) -> Result<(), String> {
    walk(manifest, &mut String::new())
}

fn walk(value: &Value, path: &mut String) -> Result<(), String> {
    match value {
        Value::String(text) => check_field(path, text),
        Value::Array(items) => {
            let len = path.len();
            for (i, item) in items.iter().enumerate() {
                path.push_str(&format!("[{i}]"));
                walk(item, path)?;
                path.truncate(len);
            }
            Ok(())
        }
        Value::Object(fields) => {
            let len = path.len();
            for (name, item) in fields {
                if name.len() > MAX_TEXT_BYTES {
                    let at = if path.is_empty() {
                        "the top level"
                    } else {
                        path
                    };
                    return Err(format!(
                        "a field name in {at} ({}...) is {} bytes long; at most {MAX_TEXT_BYTES} are allowed",
                        quoted(name),
                        name.len()
                    ));
                }
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(name);
                walk(item, path)?;
                path.truncate(len);
            }
            Ok(())
        }
        Value::Null | Value::Bool(_) | Value::Number(_) => Ok(()),
    }
}

fn check_field(path: &str, text: &str) -> Result<(), String> {
    let field = path.rsplit('.').next().unwrap_or(path);
    let max = if field == "preamble" {
        MAX_PREAMBLE_BYTES
    } else {
        MAX_TEXT_BYTES
    };
    if text.len() > max {
        return Err(format!(
            "{path} is {} bytes long ({}...); at most {max} are allowed",
            text.len(),
            quoted(text)
        ));
    }
    // Empty where a writer had nothing to hash (a scene built in a test); a data file's empty
    // checksum then fails its check against the file.
    if field.ends_with("sha256")
        && !text.is_empty()
        && !(text.len() == 64 && text.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f')))
    {
        return Err(format!(
            "{path} {:?} is not a SHA-256 (64 lower-case hex digits)",
            quoted(text)
        ));
    }
    Ok(())
}

/// The first bytes of `text` (cut at a character boundary), for an error message.
fn quoted(text: &str) -> &str {
    let mut end = text.len().min(QUOTED_BYTES);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text[..end]
}

/// Refuse raw source lines (a frame's or a gap's) with a line longer than any reader of the
/// source keeps; the message gives the line's number and length.
pub(super) fn check_raw_lines(bytes: &[u8]) -> Result<(), String> {
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if line.len() > MAX_RAW_LINE_BYTES {
            return Err(format!(
                "line {} is {} bytes long; a line of the source is at most {MAX_RAW_LINE_BYTES}",
                i + 1,
                line.len()
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const SHA: &str = "0d8408c92162245f2252697bae2c1e0745040532a73cae5174866221bb77b896";

    #[test]
    fn every_string_and_name_is_capped_and_named_by_its_path() {
        let ok = json!({"resource": "x", "frames": [{"csv_sha256": SHA, "parameters": {"values": {"d": 1.0}}}]});
        assert_eq!(check_manifest_text(&ok), Ok(()));
        let long = "é".repeat(3000);
        let nested = json!({"frames": [{"csv_sha256": SHA}, {"source_position": long}]});
        let err = check_manifest_text(&nested).unwrap_err();
        assert!(
            err.starts_with("frames[1].source_position is 6000 bytes long"),
            "{err}"
        );
        assert!(err.contains("at most 4096") && err.len() < 200, "{err}");
        let name = json!({"frames": [{"parameters": {"values": {long.clone(): 1.0}}}]});
        let err = check_manifest_text(&name).unwrap_err();
        assert!(
            err.contains("a field name in frames[0].parameters.values"),
            "{err}"
        );
        // A preamble may be longer, up to its own limit.
        let preamble = json!({"shots": [{"preamble": "p".repeat(60_000)}]});
        assert_eq!(check_manifest_text(&preamble), Ok(()));
        let preamble = json!({"shots": [{"preamble": "p".repeat(70_000)}]});
        assert!(
            check_manifest_text(&preamble)
                .unwrap_err()
                .contains("shots[0].preamble is 70000 bytes long")
        );
    }

    #[test]
    fn a_sha256_field_must_be_one() {
        for bad in ["ab", &SHA.to_uppercase(), &format!("{SHA}0")] {
            let m = json!({"gaps": [{"raw_sha256": bad}]});
            let err = check_manifest_text(&m).unwrap_err();
            assert!(
                err.starts_with("gaps[0].raw_sha256") && err.contains("not a SHA-256"),
                "{err}"
            );
        }
    }

    #[test]
    fn a_raw_line_over_the_limit_is_named() {
        assert_eq!(check_raw_lines(b"#Raw,1\n#Obj,2\n"), Ok(()));
        let mut raw = b"#Raw,1\n".to_vec();
        raw.extend(std::iter::repeat_n(b'7', MAX_RAW_LINE_BYTES + 1));
        raw.push(b'\n');
        let err = check_raw_lines(&raw).unwrap_err();
        assert!(err.starts_with("line 2 is 4097 bytes long"), "{err}");
    }
}
