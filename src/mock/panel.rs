//! Front-panel settings a mock keeps and reports but that do not shape its signal (coupling,
//! bandwidth limit, trigger sweep and coupling, display options...): each dialect lists them as
//! a table of header patterns and kinds, and one handler sets and answers them, so a client
//! that reads a setting back (as sigrok, ngscopeclient and most scripts do when they connect)
//! gets the instrument's answer, and a value outside the instrument's choices goes to the error
//! queue as the real scope would put it.

use super::header::Command;
use super::output::Output;
use std::collections::HashMap;

/// What a setting takes.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Kind {
    /// One of these mnemonics, written as the guide does (`NORMal`: `NORM` or `NORMAL` accepted,
    /// `NORM` answered), the first the power-on value.
    Choice(&'static [&'static str]),
    /// On or off (`1`/`ON`, `0`/`OFF`), answered as `on` and `off` say; with its power-on value.
    Flag {
        default: bool,
        on: &'static str,
        off: &'static str,
    },
    /// A number within a range, answered in the dialect's number format.
    Number { default: f64, min: f64, max: f64 },
    /// Read only: the query answers this text.
    Fixed(&'static str),
}

/// One row of a dialect's table.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    pub pattern: &'static str,
    pub kind: Kind,
}

/// The short form of a mnemonic: its capitals and digits (`NORMal` -> `NORM`).
fn short(mnemonic: &str) -> String {
    mnemonic
        .chars()
        .filter(|c| !c.is_ascii_lowercase())
        .collect()
}

/// Which of `options` the argument names, in short or long form.
pub(crate) fn choose(args: &str, options: &[&'static str]) -> Option<&'static str> {
    let arg = args.trim().trim_matches('"').to_ascii_uppercase();
    options
        .iter()
        .copied()
        .find(|o| arg == short(o) || arg == o.to_ascii_uppercase())
}

/// An on/off argument.
pub(crate) fn flag_arg(args: &str) -> Option<bool> {
    match args.trim().to_ascii_uppercase().as_str() {
        "1" | "ON" => Some(true),
        "0" | "OFF" => Some(false),
        _ => None,
    }
}

/// Set or answer `c` if a row of `table` matches it: `Some(handled)`, or `None` when no row does.
/// Values are kept in `values` under the header with its channel number (`CHANNEL1:COUPLING`
/// and `CHAN1:COUP` are one setting). `answer` writes a reply in the dialect's form (its header,
/// if the dialect sends one, and the value); `number` formats a number.
pub(crate) fn handle(
    table: &[Entry],
    values: &mut HashMap<String, String>,
    out: &mut Output,
    c: &Command,
    answer: &dyn Fn(&mut Output, &Command, &str),
    number: &dyn Fn(f64) -> String,
) -> Option<bool> {
    let (entry, n) = table
        .iter()
        .find_map(|e| c.matches(e.pattern).map(|n| (e, n)))?;
    let key = format!("{}#{n}", entry.pattern);
    let current = values.get(&key).cloned();
    let default = || match entry.kind {
        Kind::Choice(options) => short(options[0]),
        Kind::Flag { default, on, off } => (if default { on } else { off }).to_string(),
        Kind::Number { default, .. } => number(default),
        Kind::Fixed(text) => text.to_string(),
    };
    if c.query {
        let value = current.unwrap_or_else(default);
        answer(out, c, &value);
        return Some(true);
    }
    let stored = match entry.kind {
        Kind::Choice(options) => choose(&c.args, options).map(short),
        Kind::Flag { on, off, .. } => flag_arg(&c.args).map(|b| (if b { on } else { off }).into()),
        Kind::Number { min, max, .. } => match super::number_arg(&c.args) {
            Some(v) if (min..=max).contains(&v) => Some(number(v)),
            Some(v) => {
                out.push_error(format!(
                    "-222,\"Data out of range; {} {v}\"",
                    c.header.chars().take(40).collect::<String>()
                ));
                Some(number(v.clamp(min, max)))
            }
            None => None,
        },
        Kind::Fixed(_) => {
            out.push_error(format!(
                "-113,\"Undefined header; {} is a query only\"",
                c.header.chars().take(40).collect::<String>()
            ));
            return Some(true);
        }
    };
    match stored {
        Some(v) => {
            values.insert(key, v);
        }
        None => out.push_error(format!(
            "-224,\"Illegal parameter value; {} {}\"",
            c.header.chars().take(40).collect::<String>(),
            c.args.chars().take(40).collect::<String>()
        )),
    }
    Some(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE: &[Entry] = &[
        Entry {
            pattern: "CHANnel#:COUPling",
            kind: Kind::Choice(&["DC", "AC", "GND"]),
        },
        Entry {
            pattern: "CHANnel#:BWLimit",
            kind: Kind::Choice(&["OFF", "20M"]),
        },
        Entry {
            pattern: "CHANnel#:INVert",
            kind: Kind::Flag {
                default: false,
                on: "1",
                off: "0",
            },
        },
    ];

    fn run(values: &mut HashMap<String, String>, out: &mut Output, line: &str) {
        let c = Command::parse(line).unwrap();
        let answered = handle(TABLE, values, out, &c, &|out, _, v| out.reply(v), &|v| {
            format!("{v:e}")
        });
        assert_eq!(answered, Some(true), "{line}");
    }

    fn read(out: &mut Output) -> String {
        let mut buf = vec![0u8; 1000];
        let n = out.read_into(&mut buf);
        String::from_utf8(buf[..n].to_vec()).unwrap()
    }

    #[test]
    fn settings_read_back_per_channel_and_bad_values_go_to_the_error_queue() {
        let (mut values, mut out) = (HashMap::new(), Output::new(10_000));
        run(&mut values, &mut out, ":CHAN2:COUP?");
        assert_eq!(read(&mut out), "DC\n");
        run(&mut values, &mut out, ":CHANNEL2:COUPLING ac");
        run(&mut values, &mut out, ":CHAN2:COUP?");
        run(&mut values, &mut out, ":CHAN1:COUP?");
        assert_eq!(read(&mut out), "AC\nDC\n");
        run(&mut values, &mut out, ":CHAN1:INV ON");
        run(&mut values, &mut out, ":CHAN1:INV?");
        assert_eq!(read(&mut out), "1\n");
        run(&mut values, &mut out, ":CHAN1:COUP XYZ");
        assert!(out.next_error().starts_with("-224,"));
        let none = handle(
            TABLE,
            &mut values,
            &mut out,
            &Command::parse(":TIM:SCAL?").unwrap(),
            &|out, _, v| out.reply(v),
            &|v| v.to_string(),
        );
        assert_eq!(none, None);
    }
}
