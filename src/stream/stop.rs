//! Why a streamed capture (the ams text stream, tprf's own rig) stopped, shared by both
//! recorders and the commands that report them.

/// Why the recorder stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stop {
    /// Every requested frame taken.
    Complete,
    /// Asked to stop (Ctrl-C).
    Interrupted,
    /// No frame completed for the frame timeout; the message says what did arrive.
    NoFrames(String),
    /// The port failed or went away.
    Port(String),
}

impl Stop {
    /// Why the capture is incomplete, as its manifest records it; None when it is complete.
    pub fn reason(&self) -> Option<String> {
        match self {
            Stop::Complete => None,
            Stop::Interrupted => Some("interrupted (Ctrl-C)".to_string()),
            Stop::NoFrames(why) | Stop::Port(why) => Some(why.clone()),
        }
    }
}
