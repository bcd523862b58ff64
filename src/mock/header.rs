//! SCPI header matching for the mock instruments: `CHANnel#:SCALe` matches `:CHAN1:SCAL`,
//! `chan1:scale` and `CHANNEL1:SCALE`, as instruments accept short and long forms alike.

/// One parsed program message unit: `HEADER[?] [ARGS]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Command {
    /// Upper-cased, without a leading colon or the trailing `?`.
    pub header: String,
    pub query: bool,
    pub args: String,
}

impl Command {
    /// Parse one unit; `None` for an empty one.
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
}
