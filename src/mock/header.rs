//! SCPI headers for the mock instruments: a program message split into its units, each given
//! its full header by the compound-header rule (`DATA:ENC RIB;WID 1` is `DATA:ENC RIB` then
//! `DATA:WID 1`), and header matching (`CHANnel#:SCALe` matches `:CHAN1:SCAL`, `chan1:scale` and
//! `CHANNEL1:SCALE`, as instruments accept short and long forms alike).

/// One parsed program message unit: `HEADER[?] [ARGS]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Command {
    /// Upper-cased, without a leading colon or the trailing `?`.
    pub header: String,
    pub query: bool,
    pub args: String,
}

/// The units of one program message (a line), each with its full header.
///
/// Units are separated by `;` outside quoted strings. Their headers follow the compound-header
/// rule of SCPI-99 volume 1 section 6.2.4 ("Traversal of the header tree", after IEEE 488.2
/// section 7.6.1): the parser keeps a current path, at the root when a message starts; a header
/// with a leading colon starts from the root, one without it is taken relative to the current
/// path; after each command header the current path is that header's path, all its nodes but
/// the last (the root for a one-node header); a common command (`*XXX`) is taken as it is and
/// leaves the current path alone. So `CH1:SCA 1;OFFS 0` sets `CH1:OFFS`, while
/// `CH1:SCA 1;:HOR:SCA 1e-6` and `HEAD 0;DATA:ENC RIB` start again from the root.
pub(crate) fn program_message_units(message: &str) -> Vec<Command> {
    let mut units = Vec::new();
    // The current path: upper-cased nodes, each followed by ':' (empty at the root).
    let mut path = String::new();
    for text in split_outside_quotes(message) {
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let Some(mut command) = Command::parse(text) else {
            continue;
        };
        if text.starts_with('*') {
            units.push(command);
            continue;
        }
        if !text.starts_with(':') && !path.is_empty() {
            command.header.insert_str(0, &path);
        }
        path = match command.header.rfind(':') {
            Some(at) => command.header[..=at].to_string(),
            None => String::new(),
        };
        units.push(command);
    }
    units
}

/// `message` cut at each `;` that is not inside a `"..."` or `'...'` string (IEEE 488.2 string
/// program data may hold a `;`: a channel label, a file name).
fn split_outside_quotes(message: &str) -> Vec<&str> {
    let mut parts = Vec::new();
    let mut quote: Option<char> = None;
    let mut start = 0;
    for (at, c) in message.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == ';' => {
                parts.push(&message[start..at]);
                start = at + 1;
            }
            None => {}
        }
    }
    parts.push(&message[start..]);
    parts
}

impl Command {
    /// Parse one unit, its header as written (see [`program_message_units`] for the full
    /// header of a unit after the first); `None` for an empty one.
    pub fn parse(text: &str) -> Option<Command> {
        let text = text.trim();
        if text.is_empty() {
            return None;
        }
        let (head, args) = match text.find(|c: char| c.is_ascii_whitespace()) {
            Some(at) => (&text[..at], text[at..].trim()),
            None => (text, ""),
        };
        let head = head.trim_start_matches(':');
        let (head, query) = match head.strip_suffix('?') {
            Some(h) => (h, true),
            None => (head, false),
        };
        Some(Command {
            header: head.to_ascii_uppercase(),
            query,
            args: args.to_string(),
        })
    }

    /// Whether the header matches `pattern`; a `#` in the pattern stands for a channel number,
    /// which is returned (0 when the pattern has none).
    pub fn matches(&self, pattern: &str) -> Option<u8> {
        let mut suffix = 0;
        let mut nodes = self.header.split(':');
        for node_pattern in pattern.split(':') {
            let node = nodes.next()?;
            let (name_pattern, wants_number) = match node_pattern.strip_suffix('#') {
                Some(p) => (p, true),
                None => (node_pattern, false),
            };
            let name = if wants_number {
                let digits = node.len() - node.trim_end_matches(|c: char| c.is_ascii_digit()).len();
                let (name, number) = node.split_at(node.len() - digits);
                suffix = if number.is_empty() {
                    1
                } else {
                    number.parse().ok().filter(|&n: &u8| (1..=8).contains(&n))?
                };
                name
            } else {
                node
            };
            // The short form is the pattern's capitals, the long form all of it; `name` is
            // upper case already. Compared in place: every command is matched against dozens
            // of patterns, and allocating the forms each time was most of the mock's parsing.
            let mut capitals = name_pattern.bytes().filter(|b| !b.is_ascii_lowercase());
            let short =
                name.bytes().all(|b| capitals.next() == Some(b)) && capitals.next().is_none();
            if !short && !name.eq_ignore_ascii_case(name_pattern) {
                return None;
            }
        }
        match nodes.next() {
            None => Some(suffix),
            Some(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_and_long_forms_with_channel_numbers() {
        let c = Command::parse(":chan2:scal 0.5").unwrap();
        assert_eq!(c.matches("CHANnel#:SCALe"), Some(2));
        assert_eq!(c.args, "0.5");
        let c = Command::parse("CHANNEL3:SCALE?").unwrap();
        assert!(c.query);
        assert_eq!(c.matches("CHANnel#:SCALe"), Some(3));
        assert_eq!(c.matches("CHANnel#"), None);
        assert_eq!(
            Command::parse("CHA1:SCAL 1")
                .unwrap()
                .matches("CHANnel#:SCALe"),
            None
        );
        assert_eq!(
            Command::parse("CHAN9:SCAL 1")
                .unwrap()
                .matches("CHANnel#:SCALe"),
            None
        );
        assert_eq!(Command::parse("*IDN?").unwrap().matches("*IDN"), Some(0));
        assert_eq!(Command::parse("  ").map(|c| c.header), None);
    }

    /// The units of `message` as (header, query, args).
    fn units(message: &str) -> Vec<(String, bool, String)> {
        program_message_units(message)
            .into_iter()
            .map(|c| (c.header, c.query, c.args))
            .collect()
    }

    fn unit(header: &str, query: bool, args: &str) -> (String, bool, String) {
        (header.to_string(), query, args.to_string())
    }

    #[test]
    fn a_header_without_a_colon_after_a_compound_one_is_relative_to_its_path() {
        assert_eq!(
            units("DATA:ENC RIB;WID 1"),
            [unit("DATA:ENC", false, "RIB"), unit("DATA:WID", false, "1")]
        );
        assert_eq!(
            units("ACQ:STOPA SEQ;REPE 1"),
            [
                unit("ACQ:STOPA", false, "SEQ"),
                unit("ACQ:REPE", false, "1")
            ]
        );
        // A space after the ';' is allowed; queries keep their own '?'.
        assert_eq!(
            units("DATA:SOURCE CH1, CH2;START 0; STOP 100000;STOP?"),
            [
                unit("DATA:SOURCE", false, "CH1, CH2"),
                unit("DATA:START", false, "0"),
                unit("DATA:STOP", false, "100000"),
                unit("DATA:STOP", true, ""),
            ]
        );
    }

    #[test]
    fn a_leading_colon_resets_to_the_root_and_a_common_command_keeps_the_path() {
        assert_eq!(
            units("CH1:SCA 1;:HOR:SCA 1e-6"),
            [unit("CH1:SCA", false, "1"), unit("HOR:SCA", false, "1e-6")]
        );
        assert_eq!(
            units("*CLS;:CH1:SCA?"),
            [unit("*CLS", false, ""), unit("CH1:SCA", true, "")]
        );
        // *ESE between two units: the second is still relative to CH1.
        assert_eq!(
            units("CH1:SCA 1;*ESE 1;OFFS 0"),
            [
                unit("CH1:SCA", false, "1"),
                unit("*ESE", false, "1"),
                unit("CH1:OFFS", false, "0"),
            ]
        );
        // Each message starts at the root: nothing carries over from the line before.
        assert_eq!(units("SCA?"), [unit("SCA", true, "")]);
    }

    #[test]
    fn nested_paths_descend_and_one_node_headers_return_to_the_root() {
        // TRIG:A:EDGE:SOU sets the path to TRIG:A:EDGE:, so SLO is TRIG:A:EDGE:SLO, and that
        // keeps the same path for COUP.
        assert_eq!(
            units("TRIG:A:EDGE:SOU CH2;SLO FALL;COUP DC"),
            [
                unit("TRIG:A:EDGE:SOU", false, "CH2"),
                unit("TRIG:A:EDGE:SLO", false, "FALL"),
                unit("TRIG:A:EDGE:COUP", false, "DC"),
            ]
        );
        // A relative header with nodes of its own descends further: path TRIG:A:, then
        // LEV:CH1 is TRIG:A:LEV:CH1 and the path becomes TRIG:A:LEV:.
        assert_eq!(
            units("TRIG:A:MOD NORM;LEV:CH1 0.5;CH2 0.25"),
            [
                unit("TRIG:A:MOD", false, "NORM"),
                unit("TRIG:A:LEV:CH1", false, "0.5"),
                unit("TRIG:A:LEV:CH2", false, "0.25"),
            ]
        );
        // HEAD has one node: the path after it is the root, so DATA:ENC is absolute.
        assert_eq!(
            units("HEAD 0;DATA:ENC RIB"),
            [unit("HEAD", false, "0"), unit("DATA:ENC", false, "RIB")]
        );
    }

    #[test]
    fn a_semicolon_inside_a_quoted_string_does_not_split_the_unit() {
        assert_eq!(
            units("CH1:LAB:NAM \"a;b\";:CH1:SCA?"),
            [
                unit("CH1:LAB:NAM", false, "\"a;b\""),
                unit("CH1:SCA", true, ""),
            ]
        );
        assert_eq!(units(";;  ;"), []);
    }
}
