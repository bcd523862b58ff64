//! Faults a mock text rig puts into its stream on purpose (`tprf mock-rig --text --fault ...`),
//! each at a frame and a line of it, so a test of the reader knows exactly which frames should
//! arrive whole and which should become gaps. Frames and lines count from 1; line 31 of a frame
//! is its `#Obj` line.
//!
//! | fault | written | what the stream shows |
//! | --- | --- | --- |
//! | `start:L` | `start:12` | the stream begins at line L of frame 1, as a port opened mid-frame |
//! | `drop:F:L` | `drop:3:12` | line L of frame F never sent |
//! | `repeat:F:L` | `repeat:4:7` | line L of frame F sent twice |
//! | `corrupt:F:L` | `corrupt:5:2` | line L of frame F with a value that is not a byte (256) |
//! | `garbage:F:L` | `garbage:6:31` | a line of noise (not ASCII) after line L of frame F |
//! | `hang-up:F:L` | `hang-up:9:15` | the rig closes the port after line L of frame F |

use super::tmf882x_text::LINES_PER_FRAME;

/// The noise line `garbage` inserts: bytes that are not text, then a half-number.
pub const GARBAGE_LINE: &[u8] = b"\xff\xfe\x07 line noise ##,12,3";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextFault {
    StartAt { line: usize },
    Drop { frame: u64, line: usize },
    Repeat { frame: u64, line: usize },
    Corrupt { frame: u64, line: usize },
    Garbage { frame: u64, line: usize },
    HangUp { frame: u64, line: usize },
}

impl TextFault {
    /// Read one `--fault` value (see the table in this module's documentation).
    pub fn parse(text: &str) -> Result<TextFault, String> {
        let fields: Vec<&str> = text.split(':').collect();
        let usage = "give start:LINE, or drop, repeat, corrupt, garbage or hang-up as KIND:FRAME:LINE \
                     (frames from 1, lines 1-31)";
        let line_at = |s: &str| -> Result<usize, String> {
            match s.parse::<usize>() {
                Ok(l) if (1..=LINES_PER_FRAME).contains(&l) => Ok(l),
                _ => Err(format!(
                    "{text:?}: line {s:?} is not 1 to {LINES_PER_FRAME}"
                )),
            }
        };
        let frame_at = |s: &str| -> Result<u64, String> {
            match s.parse::<u64>() {
                Ok(f) if f >= 1 => Ok(f),
                _ => Err(format!("{text:?}: frame {s:?} is not a number from 1")),
            }
        };
        match fields[..] {
            ["start", line] => Ok(TextFault::StartAt {
                line: line_at(line)?,
            }),
            [kind, frame, line] => {
                let (frame, line) = (frame_at(frame)?, line_at(line)?);
                match kind {
                    "drop" => Ok(TextFault::Drop { frame, line }),
                    "repeat" => Ok(TextFault::Repeat { frame, line }),
                    "corrupt" => Ok(TextFault::Corrupt { frame, line }),
                    "garbage" => Ok(TextFault::Garbage { frame, line }),
                    "hang-up" => Ok(TextFault::HangUp { frame, line }),
                    _ => Err(format!("{text:?}: unknown fault {kind:?}; {usage}")),
                }
            }
            _ => Err(format!("{text:?}: {usage}")),
        }
    }
}

/// A frame's lines after the faults, and whether the rig hangs up after sending them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FaultedFrame {
    pub lines: Vec<Vec<u8>>,
    pub hang_up: bool,
}

/// Every fault of one stream.
#[derive(Debug, Clone, Default)]
pub struct FaultPlan {
    pub faults: Vec<TextFault>,
}

impl FaultPlan {
    pub fn new(faults: Vec<TextFault>) -> FaultPlan {
        FaultPlan { faults }
    }

    /// Frame `number`'s `lines` as the faulty rig sends them.
    pub fn apply(&self, number: u64, lines: Vec<Vec<u8>>) -> FaultedFrame {
        let mut out = Vec::with_capacity(lines.len() + 2);
        let mut hang_up = false;
        for (i, line) in lines.into_iter().enumerate() {
            let at = i + 1;
            let here = |f: u64, l: usize| f == number && l == at;
            let skipped = self.faults.iter().any(|f| match *f {
                TextFault::StartAt { line } => number == 1 && at < line,
                TextFault::Drop { frame, line } => here(frame, line),
                _ => false,
            });
            if !skipped {
                let corrupt = self
                    .faults
                    .iter()
                    .any(|f| matches!(*f, TextFault::Corrupt { frame, line } if here(frame, line)));
                let line = if corrupt { corrupted(&line) } else { line };
                let copies = 1 + self
                    .faults
                    .iter()
                    .filter(
                        |f| matches!(**f, TextFault::Repeat { frame, line } if here(frame, line)),
                    )
                    .count();
                for _ in 0..copies {
                    out.push(line.clone());
                }
            }
            for f in &self.faults {
                match *f {
                    TextFault::Garbage { frame, line } if here(frame, line) => {
                        out.push(GARBAGE_LINE.to_vec());
                    }
                    TextFault::HangUp { frame, line } if here(frame, line) => hang_up = true,
                    _ => {}
                }
            }
            if hang_up {
                break;
            }
        }
        FaultedFrame {
            lines: out,
            hang_up,
        }
    }
}

/// The line with its last field replaced: by 256 on a `#Raw` line (no byte slice holds it), by
/// a letter on an `#Obj` line (where 256 would still be a valid result).
fn corrupted(line: &[u8]) -> Vec<u8> {
    let cut = line.iter().rposition(|&b| b == b',').map_or(0, |i| i + 1);
    let mut out = line[..cut].to_vec();
    if line.starts_with(b"#Obj") {
        out.extend_from_slice(b"x");
    } else {
        out.extend_from_slice(b"256");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> Vec<Vec<u8>> {
        (1..=LINES_PER_FRAME)
            .map(|i| format!("#Raw,65,{},1", i - 1).into_bytes())
            .collect()
    }

    #[test]
    fn faults_parse_and_bad_ones_say_why() {
        assert_eq!(
            TextFault::parse("drop:3:12"),
            Ok(TextFault::Drop { frame: 3, line: 12 })
        );
        assert_eq!(
            TextFault::parse("start:9"),
            Ok(TextFault::StartAt { line: 9 })
        );
        assert!(TextFault::parse("drop:0:3").unwrap_err().contains("frame"));
        assert!(
            TextFault::parse("drop:1:32")
                .unwrap_err()
                .contains("1 to 31")
        );
        assert!(
            TextFault::parse("melt:1:2")
                .unwrap_err()
                .contains("unknown fault")
        );
        assert!(TextFault::parse("drop").is_err());
    }

    #[test]
    fn each_fault_touches_only_its_frame_and_line() {
        let plan = FaultPlan::new(vec![
            TextFault::StartAt { line: 5 },
            TextFault::Drop { frame: 2, line: 3 },
            TextFault::Repeat { frame: 2, line: 7 },
            TextFault::Corrupt { frame: 3, line: 1 },
            TextFault::Garbage { frame: 3, line: 31 },
            TextFault::HangUp { frame: 4, line: 10 },
        ]);
        let one = plan.apply(1, frame());
        assert_eq!(one.lines, frame()[4..].to_vec());
        let two = plan.apply(2, frame());
        let mut expect = frame();
        expect.insert(7, expect[6].clone());
        expect.remove(2);
        assert_eq!(two.lines, expect);
        let three = plan.apply(3, frame());
        assert_eq!(three.lines[0], b"#Raw,65,0,256".to_vec());
        assert_eq!(three.lines.last().unwrap(), GARBAGE_LINE);
        assert_eq!(three.lines.len(), 32);
        let four = plan.apply(4, frame());
        assert!(four.hang_up);
        assert_eq!(four.lines, frame()[..10].to_vec());
        assert_eq!(plan.apply(5, frame()).lines, frame());
    }
}
