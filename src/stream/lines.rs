//! Cutting a byte stream into lines as it arrives, in chunks that split lines anywhere, with a
//! bound on a line's length so a device that never sends a newline cannot grow memory.

/// Lines from chunks of bytes. A line longer than `max_line` bytes is handed on cut to its
/// first `max_line` bytes (so whatever reads it sees a malformed line, not nothing) and the rest
/// up to its newline is dropped.
#[derive(Debug)]
pub struct LineSplitter {
    partial: Vec<u8>,
    max_line: usize,
    /// Inside an over-long line, dropping bytes until its newline.
    dropping: bool,
}

impl LineSplitter {
    pub fn new(max_line: usize) -> LineSplitter {
        LineSplitter {
            partial: Vec::new(),
            max_line: max_line.max(1),
            dropping: false,
        }
    }

    /// Hand every line `bytes` completes (without its `\n`) to `each`, in order.
    pub fn push(&mut self, mut bytes: &[u8], mut each: impl FnMut(&[u8])) {
        while !bytes.is_empty() {
            let newline = bytes.iter().position(|&b| b == b'\n');
            let (part, rest) = match newline {
                Some(i) => (&bytes[..i], Some(&bytes[i + 1..])),
                None => (bytes, None),
            };
            if !self.dropping {
                let room = self.max_line - self.partial.len();
                self.partial
                    .extend_from_slice(&part[..part.len().min(room)]);
                if part.len() > room {
                    each(&self.partial);
                    self.partial.clear();
                    self.dropping = true;
                }
            }
            match rest {
                Some(rest) => {
                    if !self.dropping {
                        each(&self.partial);
                    }
                    self.partial.clear();
                    self.dropping = false;
                    bytes = rest;
                }
                None => break,
            }
        }
    }

    /// The unfinished last line, if any (when the stream ends).
    pub fn take_partial(&mut self) -> Option<Vec<u8>> {
        let dropping = std::mem::replace(&mut self.dropping, false);
        let partial = std::mem::take(&mut self.partial);
        (!dropping && !partial.is_empty()).then_some(partial)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn lines_of(chunks: &[&[u8]], max: usize) -> (Vec<Vec<u8>>, Option<Vec<u8>>) {
        let mut s = LineSplitter::new(max);
        let mut out = Vec::new();
        for c in chunks {
            s.push(c, |l| out.push(l.to_vec()));
        }
        (out, s.take_partial())
    }

    #[test]
    fn chunks_split_anywhere_give_the_same_lines() {
        let (lines, rest) = lines_of(&[b"ab", b"c\nde\n\nf", b"g\nh"], 100);
        assert_eq!(
            lines,
            vec![b"abc".to_vec(), b"de".to_vec(), vec![], b"fg".to_vec()]
        );
        assert_eq!(rest, Some(b"h".to_vec()));
    }

    #[test]
    fn an_over_long_line_is_cut_and_its_rest_dropped() {
        let (lines, rest) = lines_of(&[b"0123", b"456789\nok\n0123456"], 4);
        assert_eq!(
            lines,
            vec![b"0123".to_vec(), b"ok".to_vec(), b"0123".to_vec()]
        );
        assert_eq!(rest, None);
    }

    proptest! {
        #[test]
        fn splitting_matches_split_on_newline(
            text in "[ab\n]{0,60}",
            cut in proptest::collection::vec(0usize..60, 0..6),
        ) {
            let bytes = text.as_bytes();
            let mut cuts: Vec<usize> = cut.into_iter().map(|c| c.min(bytes.len())).collect();
            cuts.sort();
            let mut chunks = Vec::new();
            let mut at = 0;
            for c in cuts {
                chunks.push(&bytes[at..c]);
                at = c;
            }
            chunks.push(&bytes[at..]);
            let (mut lines, rest) = lines_of(&chunks, 1000);
            lines.extend(rest);
            let mut expected: Vec<Vec<u8>> =
                bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            if expected.last().is_some_and(Vec::is_empty) {
                expected.pop();
            }
            prop_assert_eq!(lines, expected);
        }
    }
}
