//! A mock rig's text stream served over a real pseudo-terminal pair (Unix): the host opens the
//! terminal side by its path (`/dev/pts/N`) exactly as it opens `/dev/ttyACM0`, so its serial
//! code (`device::transport::serial`) runs for real.
//!
//! The rig holds only the controlling side. While no program has the terminal side open, the
//! controlling side reports a hang-up (a Linux pty behaviour that `socat`'s `wait-slave` also
//! relies on), so the rig waits for a host before streaming, and again after a host leaves. A
//! host's serial open flushes the port's buffers, so the rig lets a new host settle before its
//! first byte: what the host then reads begins at a frame's first line unless a `start` fault
//! says otherwise. Frame numbers run on across hosts.
//!
//! The binary mode ([`serve_binary`]) puts the firmware core of `firmware/` behind the same
//! terminal: it reads the host's requests and sends what the firmware sends.

use super::text_faults::FaultPlan;
use super::tmf882x_text::TextRig;
use nix::poll::{PollFd, PollFlags, poll};
use serialport::{SerialPort, TTYPort};
use std::io::{self, Write};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often the rig looks for a host, a stop request, or a blocked write's progress.
const POLL: Duration = Duration::from_millis(50);
/// After a `hang-up` fault's last line, how long the host has to read it before the port closes
/// (closing the controlling side discards what the host has not read).
pub const HANG_UP_DRAIN: Duration = Duration::from_millis(500);

/// The controlling side of a pseudo-terminal pair, and the terminal side's path.
pub struct PtyRig {
    master: TTYPort,
    path: String,
}

impl PtyRig {
    /// A new pair. The terminal side is closed at once, so that only a host holds it open.
    pub fn open() -> io::Result<PtyRig> {
        let (mut master, terminal) = TTYPort::pair().map_err(io::Error::from)?;
        let path = terminal
            .name()
            .ok_or_else(|| io::Error::other("the pseudo-terminal's terminal side has no path"))?;
        drop(terminal);
        master.set_timeout(POLL).map_err(io::Error::from)?;
        Ok(PtyRig { master, path })
    }

    /// The terminal side, for `ASRL<path>::INSTR`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Whether some program has the terminal side open.
    pub fn host_connected(&self) -> io::Result<bool> {
        let mut fds = [PollFd::new(self.master.as_raw_fd(), PollFlags::POLLOUT)];
        poll(&mut fds, 0).map_err(io::Error::from)?;
        let events = fds[0].revents().unwrap_or(PollFlags::empty());
        Ok(!events.contains(PollFlags::POLLHUP))
    }

    /// Wait for a host; false when asked to stop first.
    pub fn wait_for_host(&self, stop: &AtomicBool) -> io::Result<bool> {
        while !stop.load(Ordering::SeqCst) {
            if self.host_connected()? {
                return Ok(true);
            }
            std::thread::sleep(POLL);
        }
        Ok(false)
    }

    /// Send all of `bytes`, waiting while the host's buffer is full. `Ok(false)` when the host
    /// went away (or a stop was asked) before they all went.
    pub fn send(&mut self, mut bytes: &[u8], stop: &AtomicBool) -> io::Result<bool> {
        while !bytes.is_empty() {
            if stop.load(Ordering::SeqCst) || !self.host_connected()? {
                return Ok(false);
            }
            match self.master.write(bytes) {
                Ok(n) => bytes = &bytes[n..],
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) => {}
                // A host that closes between the check and the write.
                Err(_) if !self.host_connected()? => return Ok(false),
                Err(e) => return Err(e),
            }
        }
        Ok(true)
    }
}

/// How fast and how long the rig streams.
#[derive(Debug, Clone, Copy)]
pub struct Pacing {
    pub frames_per_second: f64,
    /// Stop after this many frames (then wait for the host to leave); `None`: stream on.
    pub frames: Option<u64>,
    /// The pause between a host's arrival and the first byte.
    pub settle: Duration,
}

/// How a stream ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ended {
    /// Every frame asked for was sent and the host then left.
    AllSent { frames: u64 },
    /// A `hang-up` fault: the port closes after this frame's lines.
    HungUp { frame: u64 },
    /// Asked to stop.
    Stopped { frames: u64 },
}

/// What the rig reports as it goes (for its standard error).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    HostArrived {
        next_frame: u64,
    },
    /// The host left before frame `frame` was all sent.
    HostLeft {
        frame: u64,
    },
}

/// Stream `rig`'s frames, with `faults`, to whatever host opens the terminal side.
pub fn serve_text(
    pty: &mut PtyRig,
    rig: &TextRig,
    faults: &FaultPlan,
    pacing: &Pacing,
    stop: &AtomicBool,
    on_event: &mut dyn FnMut(Event),
) -> io::Result<Ended> {
    let interval = Duration::from_secs_f64(1.0 / pacing.frames_per_second);
    let mut number: u64 = 1;
    'hosts: loop {
        if !pty.wait_for_host(stop)? {
            return Ok(Ended::Stopped { frames: number - 1 });
        }
        on_event(Event::HostArrived { next_frame: number });
        std::thread::sleep(pacing.settle);
        let start = Instant::now();
        let mut sent_to_this_host: u32 = 0;
        loop {
            if stop.load(Ordering::SeqCst) {
                return Ok(Ended::Stopped { frames: number - 1 });
            }
            if let Some(all) = pacing.frames
                && number > all
            {
                while pty.host_connected()? && !stop.load(Ordering::SeqCst) {
                    std::thread::sleep(POLL);
                }
                return Ok(Ended::AllSent { frames: all });
            }
            if let Some(wait) =
                (start + interval * sent_to_this_host).checked_duration_since(Instant::now())
            {
                std::thread::sleep(wait);
            }
            let frame = faults.apply(number, rig.lines(number));
            let mut bytes = Vec::with_capacity(frame.lines.iter().map(|l| l.len() + 1).sum());
            for line in &frame.lines {
                bytes.extend_from_slice(line);
                bytes.push(b'\n');
            }
            let whole = pty.send(&bytes, stop)?;
            if !whole {
                if stop.load(Ordering::SeqCst) {
                    return Ok(Ended::Stopped { frames: number - 1 });
                }
                on_event(Event::HostLeft { frame: number });
                number += 1;
                continue 'hosts;
            }
            if frame.hang_up {
                std::thread::sleep(HANG_UP_DRAIN);
                return Ok(Ended::HungUp { frame: number });
            }
            number += 1;
            sent_to_this_host = sent_to_this_host.saturating_add(1);
        }
    }
}

impl PtyRig {
    /// Read what the host has sent, waiting at most `wait` for the first byte; 0 when nothing
    /// came (or no host is there).
    pub fn read_available(&mut self, buf: &mut [u8], wait: Duration) -> io::Result<usize> {
        use std::io::Read;
        let mut fds = [PollFd::new(self.master.as_raw_fd(), PollFlags::POLLIN)];
        let ms = wait.as_millis().min(i32::MAX as u128) as i32;
        poll(&mut fds, ms).map_err(io::Error::from)?;
        let events = fds[0].revents().unwrap_or(PollFlags::empty());
        if !events.contains(PollFlags::POLLIN) {
            return Ok(0);
        }
        match self.master.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            // A host that left between the poll and the read.
            Err(_) if !self.host_connected()? => Ok(0),
            Err(e) => Err(e),
        }
    }
}

/// What the binary rig reports as it goes: hosts numbered from 1 in the order they came.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BinaryEvent {
    HostArrived { host: u64 },
    HostLeft { host: u64 },
}

/// How a binary rig's service ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BinaryEnded {
    /// A `hang-up` fault closed the port.
    HungUp,
    /// Asked to stop.
    Stopped,
}

/// Run the firmware core on the simulated board (`rig`) for whatever host opens the terminal
/// side: requests in, replies and histogram frames out. The firmware runs on while no host is
/// there (its link then takes nothing: frames queue and drop as on a board whose host stopped
/// reading, and an armed pulser disarms when its heartbeat stops).
pub fn serve_binary(
    pty: &mut PtyRig,
    rig: &mut super::rig::BinaryRig,
    settle: Duration,
    stop: &AtomicBool,
    on_event: &mut dyn FnMut(BinaryEvent),
) -> io::Result<BinaryEnded> {
    let mut buf = vec![0u8; 4096];
    let mut hosts: u64 = 0;
    loop {
        // No host: keep the firmware's clock running.
        while !pty.host_connected()? {
            if stop.load(Ordering::SeqCst) {
                return Ok(BinaryEnded::Stopped);
            }
            rig.pump(&[], false);
            std::thread::sleep(Duration::from_millis(5));
        }
        hosts += 1;
        on_event(BinaryEvent::HostArrived { host: hosts });
        // A serial open flushes the port: bytes sent at once could be lost.
        let settled = Instant::now() + settle;
        while Instant::now() < settled {
            rig.pump(&[], false);
            std::thread::sleep(Duration::from_millis(5));
        }
        loop {
            if stop.load(Ordering::SeqCst) {
                return Ok(BinaryEnded::Stopped);
            }
            let n = pty.read_available(&mut buf, Duration::from_millis(2))?;
            let pumped = rig.pump(&buf[..n], true);
            if !pumped.bytes.is_empty() && !pty.send(&pumped.bytes, stop)? {
                if stop.load(Ordering::SeqCst) {
                    return Ok(BinaryEnded::Stopped);
                }
                on_event(BinaryEvent::HostLeft { host: hosts });
                break;
            }
            if pumped.hang_up {
                std::thread::sleep(HANG_UP_DRAIN);
                return Ok(BinaryEnded::HungUp);
            }
            if !pty.host_connected()? {
                on_event(BinaryEvent::HostLeft { host: hosts });
                break;
            }
        }
    }
}
