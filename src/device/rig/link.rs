//! One connection to the rig: requests sent with a fresh tag and answered by the reply with that
//! tag; bytes cut into frames at their zero delimiters, each checked (COBS, CRC-16, version,
//! length) by the protocol crate. Whatever arrives that is not the awaited reply (histogram
//! frames, frames that fail their checks, replies to nothing) waits in order for
//! [`RigLink::next_incoming`], so a request in the middle of a stream loses no frame.

use crate::device::transport::Transport;
use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};
use tprf_protocol::{
    DecodeError, ErrorCode, FrameReader, HistogramFrame, Identity, MAX_FRAME_LEN, PulseConfig,
    Request, Response, Status, TriggerConfig,
};

/// How long a request waits for its reply unless told otherwise.
pub const DEFAULT_REPLY_TIMEOUT: Duration = Duration::from_secs(2);
/// One read's wait, so a deadline is seen within it.
const POLL: Duration = Duration::from_millis(20);

/// Something the rig sent that no request was waiting for.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// A histogram frame that passed every check, and its size on the wire (delimiter
    /// included).
    Histogram {
        frame: Box<HistogramFrame>,
        wire_bytes: usize,
        /// Bytes received on this link up to and including the frame's delimiter.
        ends_at: u64,
    },
    /// A frame that failed its checks (a corrupted frame: its CRC), refused, with its bytes.
    Refused { error: DecodeError, bytes: Vec<u8> },
    /// A frame longer than any message, dropped up to its delimiter.
    TooLong,
    /// A reply whose tag no request is waiting for (tag 0: the firmware's answer to a frame it
    /// could not decode).
    Stray { tag: u16, response: Response },
}

#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("{port}: {source}")]
    Io { port: String, source: io::Error },
    #[error("{port}: no reply to {request} within {seconds} s")]
    NoReply {
        port: String,
        request: &'static str,
        seconds: f64,
    },
    #[error("{port}: the rig refused {request}: {} (code {})", code.describe(), *code as u8)]
    Refused {
        port: String,
        request: &'static str,
        code: ErrorCode,
    },
    #[error("{port}: {request} was answered with {got}")]
    Unexpected {
        port: String,
        request: &'static str,
        got: String,
    },
}

impl RigError {
    /// The refusal code, when the rig refused.
    pub fn code(&self) -> Option<ErrorCode> {
        match self {
            RigError::Refused { code, .. } => Some(*code),
            _ => None,
        }
    }
}

pub struct RigLink<T: Transport> {
    port: T,
    name: String,
    reader: Box<FrameReader<MAX_FRAME_LEN>>,
    next_tag: u16,
    incoming: VecDeque<Incoming>,
    /// Every byte received since [`Self::take_received`] last ran (for a stream log).
    received: Vec<u8>,
    /// Bytes received on this link in all.
    consumed: u64,
}

fn request_name(r: &Request) -> &'static str {
    match r {
        Request::Identify => "Identify",
        Request::SetPulse(_) => "SetPulse",
        Request::Arm => "Arm",
        Request::Disarm => "Disarm",
        Request::Fire => "Fire",
        Request::SetTrigger(_) => "SetTrigger",
        Request::StartStream { .. } => "StartStream",
        Request::StopStream => "StopStream",
        Request::GetStatus => "GetStatus",
        Request::Heartbeat => "Heartbeat",
    }
}

impl<T: Transport> RigLink<T> {
    pub fn new(port: T) -> RigLink<T> {
        let name = port.describe();
        RigLink {
            port,
            name,
            reader: Box::new(FrameReader::new()),
            next_tag: 1,
            incoming: VecDeque::new(),
            received: Vec::new(),
            consumed: 0,
        }
    }

    /// The port, as the user would name it.
    pub fn describe(&self) -> &str {
        &self.name
    }

    /// The bytes received since the last call, in arrival order.
    pub fn take_received(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.received)
    }

    fn io(&self, source: io::Error) -> RigError {
        RigError::Io {
            port: self.name.clone(),
            source,
        }
    }

    /// Send `request` and wait up to `timeout` for its reply. A refusal is an error naming the
    /// code.
    pub fn request(&mut self, request: Request, timeout: Duration) -> Result<Response, RigError> {
        let name = request_name(&request);
        let tag = self.next_tag;
        // Tag 0 is what the firmware answers undecodable frames with; never use it.
        self.next_tag = self.next_tag.checked_add(1).unwrap_or(1);
        let mut buf = [0u8; 64];
        let n = request
            .encode(tag, &mut buf)
            .map_err(|e| self.io(io::Error::other(e)))?;
        self.port
            .write_all(&buf[..n])
            .and_then(|()| self.port.flush())
            .map_err(|e| self.io(e))?;
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(reply) = self.read_until(deadline, Some(tag))? {
                return match reply {
                    Response::Refused { code, .. } => Err(RigError::Refused {
                        port: self.name.clone(),
                        request: name,
                        code,
                    }),
                    other => Ok(other),
                };
            }
            if Instant::now() >= deadline {
                return Err(RigError::NoReply {
                    port: self.name.clone(),
                    request: name,
                    seconds: timeout.as_secs_f64(),
                });
            }
        }
    }

    /// Send `request` and expect an acknowledgement.
    fn acked(&mut self, request: Request) -> Result<(), RigError> {
        let name = request_name(&request);
        match self.request(request, DEFAULT_REPLY_TIMEOUT)? {
            Response::Ack { .. } => Ok(()),
            other => Err(self.unexpected(name, &other)),
        }
    }

    fn unexpected(&self, request: &'static str, got: &Response) -> RigError {
        RigError::Unexpected {
            port: self.name.clone(),
            request,
            got: format!("{got:?}").chars().take(200).collect(),
        }
    }

    pub fn identify(&mut self) -> Result<Identity, RigError> {
        match self.request(Request::Identify, DEFAULT_REPLY_TIMEOUT)? {
            Response::Identity(id) => Ok(id),
            other => Err(self.unexpected("Identify", &other)),
        }
    }

    pub fn status(&mut self) -> Result<Status, RigError> {
        match self.request(Request::GetStatus, DEFAULT_REPLY_TIMEOUT)? {
            Response::Status(s) => Ok(s),
            other => Err(self.unexpected("GetStatus", &other)),
        }
    }

    pub fn set_pulse(&mut self, pulse: PulseConfig) -> Result<(), RigError> {
        self.acked(Request::SetPulse(pulse))
    }

    pub fn set_trigger(&mut self, trigger: TriggerConfig) -> Result<(), RigError> {
        self.acked(Request::SetTrigger(trigger))
    }

    pub fn arm(&mut self) -> Result<(), RigError> {
        self.acked(Request::Arm)
    }

    pub fn disarm(&mut self) -> Result<(), RigError> {
        self.acked(Request::Disarm)
    }

    pub fn fire(&mut self) -> Result<(), RigError> {
        self.acked(Request::Fire)
    }

    pub fn heartbeat(&mut self) -> Result<(), RigError> {
        self.acked(Request::Heartbeat)
    }

    pub fn start_stream(&mut self, spad_map: u8, rate_hz: u16) -> Result<(), RigError> {
        self.acked(Request::StartStream { spad_map, rate_hz })
    }

    pub fn stop_stream(&mut self) -> Result<(), RigError> {
        self.acked(Request::StopStream)
    }

    /// The next thing the rig sent that no request took, waiting up to `timeout`; `None` when
    /// nothing came.
    pub fn next_incoming(&mut self, timeout: Duration) -> Result<Option<Incoming>, RigError> {
        if let Some(next) = self.incoming.pop_front() {
            return Ok(Some(next));
        }
        let deadline = Instant::now() + timeout;
        loop {
            self.read_until(deadline, None)?;
            if let Some(next) = self.incoming.pop_front() {
                return Ok(Some(next));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }

    /// Read what has arrived (one read, waiting at most until `deadline`), queueing everything
    /// but the reply tagged `awaited`, which is returned when it came.
    fn read_until(
        &mut self,
        deadline: Instant,
        awaited: Option<u16>,
    ) -> Result<Option<Response>, RigError> {
        let wait = deadline
            .saturating_duration_since(Instant::now())
            .clamp(Duration::from_millis(1), POLL);
        self.port.set_timeout(wait).map_err(|e| self.io(e))?;
        let mut buf = [0u8; 8192];
        let n = match self.port.read(&mut buf) {
            Ok(0) => {
                return Err(self.io(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    "the port closed",
                )));
            }
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                return Ok(None);
            }
            Err(e) => return Err(self.io(e)),
        };
        self.received.extend_from_slice(&buf[..n]);
        let mut found = None;
        for &b in &buf[..n] {
            self.consumed += 1;
            let Some(frame) = self.reader.push(b) else {
                continue;
            };
            let frame = match frame {
                Ok(frame) => frame,
                Err(_) => {
                    self.incoming.push_back(Incoming::TooLong);
                    continue;
                }
            };
            let wire_bytes = frame.len() + 1;
            let kept = frame.to_vec();
            match Response::decode(frame) {
                Ok((_, Response::Histogram(h))) => self.incoming.push_back(Incoming::Histogram {
                    frame: Box::new(h),
                    wire_bytes,
                    ends_at: self.consumed,
                }),
                Ok((tag, response)) if Some(tag) == awaited && found.is_none() => {
                    found = Some(response)
                }
                Ok((tag, response)) => self.incoming.push_back(Incoming::Stray { tag, response }),
                Err(error) => {
                    let mut bytes = kept;
                    bytes.push(0);
                    self.incoming.push_back(Incoming::Refused { error, bytes });
                }
            }
        }
        Ok(found)
    }
}
