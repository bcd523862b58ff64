//! Finding where a JSON path sits in the source text, as a byte offset or a line and column.
//!
//! serde reports a position only for errors it finds while parsing, and for an internally tagged
//! object it reports the position after the whole object; checks made later (an unknown material
//! name, a mesh that fails to load) and those tagged objects find their position again here.

use super::path::{JsonPath, Segment};

/// Line and column (1-based) of the value at `path` in `text`, or of the deepest ancestor that
/// exists. `text` must be valid JSON (it parsed already).
pub fn locate(text: &str, path: &JsonPath) -> (usize, usize) {
    line_col(text, locate_offset(text, path))
}

/// Byte offset of the value at `path` (or of its deepest existing ancestor).
pub fn locate_offset(text: &str, path: &JsonPath) -> usize {
    let bytes = text.as_bytes();
    let mut pos = skip_ws(bytes, 0);
    for seg in &path.0 {
        match find_child(bytes, pos, seg) {
            Some(child) => pos = child,
            None => break,
        }
    }
    pos
}

/// serde reads an internally tagged object (`{"type": ..., ...}`) whole before checking its
/// fields, so an error inside it arrives with the object's path and the position after it.
/// Find the field the message is about: the key an "unknown field `k`" names, or the one
/// number field whose value is the "got X" of a range error. `None` when no single field fits.
pub fn refine_inside_object(text: &str, object: &JsonPath, message: &str) -> Option<JsonPath> {
    let start = locate_offset(text, object);
    let value: serde_json::Value = serde_json::Deserializer::from_str(&text[start..])
        .into_iter()
        .next()?
        .ok()?;
    if !value.is_object() {
        return None;
    }
    let mut found = Vec::new();
    if let Some(key) = message
        .strip_prefix("unknown field `")
        .and_then(|r| r.split('`').next())
    {
        find_fields(&value, object, &mut |k, _| k == key, &mut found);
    } else if let Some(got) = message
        .rsplit("got ")
        .next()
        .filter(|_| message.contains("got "))
    {
        let target: f64 = got
            .trim_end_matches(|c: char| !c.is_ascii_digit())
            .parse()
            .ok()?;
        find_fields(
            &value,
            object,
            &mut |_, v| v.as_f64() == Some(target),
            &mut found,
        );
    }
    if found.len() == 1 { found.pop() } else { None }
}

/// Paths of the fields (in nested objects, not arrays) for which `want(key, value)` holds.
fn find_fields(
    value: &serde_json::Value,
    at: &JsonPath,
    want: &mut dyn FnMut(&str, &serde_json::Value) -> bool,
    found: &mut Vec<JsonPath>,
) {
    if let serde_json::Value::Object(map) = value {
        for (k, v) in map {
            if want(k, v) {
                found.push(at.key(k));
            }
            find_fields(v, &at.key(k), want, found);
        }
    }
}

fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text[..pos.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn skip_ws(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && b[i].is_ascii_whitespace() {
        i += 1;
    }
    i
}

/// Start of the child value `seg` of the container starting at `pos`.
fn find_child(b: &[u8], pos: usize, seg: &Segment) -> Option<usize> {
    match (b.get(pos)?, seg) {
        (b'{', Segment::Key(key)) => {
            let mut i = skip_ws(b, pos + 1);
            while b.get(i) == Some(&b'"') {
                let key_end = skip_string(b, i)?;
                let this_key: String = serde_json::from_slice(&b[i..key_end]).ok()?;
                i = skip_ws(b, key_end);
                if b.get(i) != Some(&b':') {
                    return None;
                }
                let value = skip_ws(b, i + 1);
                if &this_key == key {
                    return Some(value);
                }
                i = skip_ws(b, skip_value(b, value)?);
                if b.get(i) == Some(&b',') {
                    i = skip_ws(b, i + 1);
                }
            }
            None
        }
        (b'[', Segment::Index(n)) => {
            let mut i = skip_ws(b, pos + 1);
            let mut k = 0;
            while i < b.len() && b[i] != b']' {
                if k == *n {
                    return Some(i);
                }
                i = skip_ws(b, skip_value(b, i)?);
                if b.get(i) == Some(&b',') {
                    i = skip_ws(b, i + 1);
                }
                k += 1;
            }
            None
        }
        _ => None,
    }
}

/// Index just past the string starting at `i` (which is a quote).
fn skip_string(b: &[u8], mut i: usize) -> Option<usize> {
    i += 1;
    while i < b.len() {
        match b[i] {
            b'\\' => i += 2,
            b'"' => return Some(i + 1),
            _ => i += 1,
        }
    }
    None
}

/// Index just past the value starting at `i`.
fn skip_value(b: &[u8], i: usize) -> Option<usize> {
    match *b.get(i)? {
        b'"' => skip_string(b, i),
        b'{' | b'[' => {
            let mut depth = 0usize;
            let mut j = i;
            while j < b.len() {
                match b[j] {
                    b'"' => {
                        j = skip_string(b, j)?;
                        continue;
                    }
                    b'{' | b'[' => depth += 1,
                    b'}' | b']' => {
                        depth -= 1;
                        if depth == 0 {
                            return Some(j + 1);
                        }
                    }
                    _ => {}
                }
                j += 1;
            }
            None
        }
        _ => {
            let mut j = i;
            while j < b.len() && !matches!(b[j], b',' | b'}' | b']') && !b[j].is_ascii_whitespace()
            {
                j += 1;
            }
            Some(j)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "{\n  \"a\": {\"b\": [1, {\"c\": \"x]\"}, 3]},\n  \"d\": 4\n}";

    #[test]
    fn paths_are_found_at_their_line_and_column() {
        let p = JsonPath::root().key("a").key("b").index(1).key("c");
        assert_eq!(p.to_string(), "a.b[1].c");
        assert_eq!(locate(DOC, &p), (2, 24));
        assert_eq!(locate(DOC, &JsonPath::root().key("d")), (3, 8));
        assert_eq!(
            locate(DOC, &JsonPath::root().key("a").key("b").index(2)),
            (2, 31)
        );
    }

    #[test]
    fn a_missing_path_falls_back_to_its_deepest_ancestor() {
        let p = JsonPath::root().key("a").key("missing");
        assert_eq!(locate(DOC, &p), (2, 8));
    }
}
