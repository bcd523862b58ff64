//! The mock of tprf's own rig in binary mode (`tprf mock-rig --binary`, and in process as
//! `mock::tprf-rig`): the real firmware core (`firmware/core`) against the simulated board
//! (`firmware/sim`: its TMF882x on the `embedded-hal` I2C traits, pulser, interlock), run on the
//! wall clock, speaking the framed protocol of `firmware/protocol` in bytes.
//!
//! The simulated sensor's histograms are the text mock's ([`TextRig`]): the scene rendered once
//! through the `tmf8820` preset, a fresh shot-noise draw per measurement, so both modes of the
//! mock rig show one scene the same way. Measurement `k` (from 0) of the simulated sensor is the
//! text rig's frame `k + 1`.
//!
//! Faults ([`RigFaults`]) act on the histogram frames the firmware sends, by sequence number,
//! after the firmware made them: a frame dropped on the link, a frame with a byte flipped (its
//! CRC no longer matches), or the port closed after a frame.

use super::rig_faults::{FaultAction, RigFaults};
use super::tmf882x_text::TextRig;
use super::trigger_line::TriggerLine;
use std::sync::Arc;
use std::time::Instant;
use tprf_firmware_sim::{HistogramSource, MockRig};
use tprf_protocol::{BINS, CHANNELS};

/// The longest simulated time one main-loop pass covers.
const MAX_PASS_NS: u64 = 1_000_000;
/// Passes per pump at most (a second of simulated time, at least).
const MAX_PASSES_PER_PUMP: usize = 1000;

/// The name `mock::NAME` opens the in-process binary rig by.
pub const MOCK_RIG_NAME: &str = "tprf-rig";

/// The simulated TMF882x's measurements: the text rig's frames, channel 0 its reference.
pub struct SceneHistograms(pub Arc<TextRig>);

impl HistogramSource for SceneHistograms {
    fn histogram(&mut self, k: u32, out: &mut [[u32; BINS]; CHANNELS]) {
        *out = measurement_counts(&self.0, k);
    }
}

/// The counts the simulated sensor reports for measurement `k`, as a frame carries them.
pub fn measurement_counts(rig: &TextRig, k: u32) -> [[u32; BINS]; CHANNELS] {
    let frame = rig.frame(u64::from(k) + 1);
    let channels = std::iter::once(&frame.reference).chain(frame.zones.iter());
    let mut out = [[0; BINS]; CHANNELS];
    for (row, counts) in out.iter_mut().zip(channels) {
        for (c, &v) in row.iter_mut().zip(counts.iter()) {
            // The text rig's draws are whole numbers capped at 24 bits.
            *c = v as u32;
        }
    }
    out
}

/// What [`BinaryRig::pump`] produced: bytes for the host, and whether a fault closes the port.
#[derive(Debug, Default)]
pub struct Pumped {
    pub bytes: Vec<u8>,
    /// A `hang-up` fault: close the port once `bytes` are sent.
    pub hang_up: bool,
}

/// The firmware on the simulated board, driven by the wall clock.
pub struct BinaryRig {
    rig: MockRig<SceneHistograms>,
    started: Instant,
    faults: RigFaults,
    /// Bytes of the frame the firmware is sending, up to its delimiter.
    partial: Vec<u8>,
    hung_up: bool,
    /// The scope's trigger input, when one is wired to the pulser's trigger output.
    trigger_line: Option<TriggerLine>,
}

impl BinaryRig {
    /// Power the simulated board up with its sensor already running its application (the sensor
    /// image is ams's and not in this repository; firmware/README.md).
    pub fn new(histograms: Arc<TextRig>, faults: RigFaults) -> BinaryRig {
        Self::on_board(
            MockRig::new(Some((SceneHistograms(histograms), true)), None, 0),
            faults,
        )
    }

    /// A pulser board without a sensor (the light source of a scope capture): nothing to
    /// render, Identify says so.
    pub fn pulser_only(faults: RigFaults) -> BinaryRig {
        Self::on_board(MockRig::new(None, None, 0), faults)
    }

    fn on_board(rig: MockRig<SceneHistograms>, faults: RigFaults) -> BinaryRig {
        BinaryRig {
            rig,
            started: Instant::now(),
            faults,
            partial: Vec::new(),
            hung_up: false,
            trigger_line: None,
        }
    }

    /// Wire the pulser's trigger output to a mock scope's trigger input.
    pub fn with_trigger_line(mut self, line: TriggerLine) -> BinaryRig {
        self.trigger_line = Some(line);
        self
    }

    /// Whether a `hang-up` fault has fired.
    pub fn hung_up(&self) -> bool {
        self.hung_up
    }

    /// Give the firmware `input` from the host, run its main loop up to now, and return what it
    /// sends (faults applied; nothing after a hang-up). `link_up` false: no host holds the
    /// port, the link takes nothing, and the firmware's queue fills and drops as on a board
    /// whose host stopped reading.
    pub fn pump(&mut self, input: &[u8], link_up: bool) -> Pumped {
        let mut out = Pumped::default();
        if self.hung_up {
            return out;
        }
        let wall_ns = self.started.elapsed().as_nanos().min(u128::from(u64::MAX)) as u64;
        self.rig.link_bytes_per_step = if link_up { usize::MAX } else { 0 };
        if !input.is_empty() {
            let behind = wall_ns.saturating_sub(self.rig.clock.now());
            self.rig.clock.advance(behind);
            self.rig.write(input);
        }
        // Catch the simulated clock up with the wall clock in steps of at most a main-loop
        // pass's worth, as the board's loop polls (one jump past a whole frame period would
        // make the simulated sensor replace a measurement being read when the host machine
        // was merely slow); each pass may spend simulated bus time reading the sensor, and a
        // bounded number of passes keeps this from spinning.
        let mut sent = Vec::new();
        for _ in 0..MAX_PASSES_PER_PUMP {
            let now = self.rig.clock.now();
            let behind = wall_ns.saturating_sub(now).min(MAX_PASS_NS);
            sent.extend(self.rig.step(behind));
            if self.rig.clock.now() >= wall_ns || self.rig.clock.now() == now {
                break;
            }
        }
        self.board_after_pass();
        for &b in &sent {
            self.partial.push(b);
            if b != 0 {
                continue;
            }
            let mut frame = std::mem::take(&mut self.partial);
            match self.faults.apply(&mut frame) {
                FaultAction::Send => out.bytes.extend_from_slice(&frame),
                FaultAction::Drop => {}
                FaultAction::SendThenHangUp => {
                    out.bytes.extend_from_slice(&frame);
                    out.hang_up = true;
                    self.hung_up = true;
                    return out;
                }
            }
        }
        out
    }

    /// What the simulated board's wiring does after a main-loop pass: the trigger edges made
    /// reach the scope, and an `interlock-open` fault opens the interlock once its burst has
    /// fired (the firmware sees it at its next poll).
    fn board_after_pass(&mut self) {
        let pulser = &self.rig.pulser;
        if let Some(line) = &self.trigger_line {
            line.publish(pulser.trigger_edges_until(self.rig.clock.now()));
        }
        if let Some(n) = self.faults.interlock_opens_after()
            && pulser.bursts() >= u64::from(n)
        {
            self.rig.interlock.set_closed(false);
        }
    }

    /// The simulated interlock (closed at power-up).
    pub fn set_interlock_closed(&mut self, closed: bool) {
        self.rig.interlock.set_closed(closed);
    }

    /// Pulses the simulated pulser emitted so far: (rising edge in ns since power-up, width).
    pub fn pulses(&self) -> Vec<(u64, u32)> {
        self.rig
            .pulser
            .pulses()
            .into_iter()
            .map(|p| (p.at, p.width_ns))
            .collect()
    }
}

/// The in-process rig behind a [`crate::device::transport::memory::MemoryTransport`]: the
/// firmware runs on a thread of its own (the simulated board is single-threaded), bytes cross
/// by channels, and a read with nothing to take waits up to 20 ms and says `TimedOut`, as a
/// quiet serial port does.
pub struct InProcessRig {
    to_rig: std::sync::mpsc::Sender<Vec<u8>>,
    from_rig: std::sync::mpsc::Receiver<Vec<u8>>,
    pending: Vec<u8>,
}

impl InProcessRig {
    /// Start the firmware thread. It ends when this side is dropped.
    pub fn start(histograms: Arc<TextRig>, faults: RigFaults) -> InProcessRig {
        Self::start_rig(move || BinaryRig::new(histograms, faults))
    }

    /// [`start`](Self::start) with the pulser's trigger output wired to `line` (a mock scope's
    /// trigger input).
    pub fn start_wired(
        histograms: Arc<TextRig>,
        faults: RigFaults,
        line: TriggerLine,
    ) -> InProcessRig {
        Self::start_rig(move || BinaryRig::new(histograms, faults).with_trigger_line(line))
    }

    /// A pulser-only rig ([`BinaryRig::pulser_only`]) whose trigger output drives `line`.
    pub fn start_pulser(faults: RigFaults, line: TriggerLine) -> InProcessRig {
        Self::start_rig(move || BinaryRig::pulser_only(faults).with_trigger_line(line))
    }

    fn start_rig(make: impl FnOnce() -> BinaryRig + Send + 'static) -> InProcessRig {
        let (to_rig, rig_in) = std::sync::mpsc::channel::<Vec<u8>>();
        let (rig_out, from_rig) = std::sync::mpsc::channel::<Vec<u8>>();
        std::thread::spawn(move || {
            let mut rig = make();
            loop {
                let input = match rig_in.recv_timeout(std::time::Duration::from_millis(2)) {
                    Ok(bytes) => bytes,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Vec::new(),
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return,
                };
                let pumped = rig.pump(&input, true);
                if !pumped.bytes.is_empty() && rig_out.send(pumped.bytes).is_err() {
                    return;
                }
                if pumped.hang_up {
                    // Dropping the sender is the port going away.
                    return;
                }
            }
        });
        InProcessRig {
            to_rig,
            from_rig,
            pending: Vec::new(),
        }
    }
}

impl std::io::Read for InProcessRig {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.pending.is_empty() {
            match self
                .from_rig
                .recv_timeout(std::time::Duration::from_millis(20))
            {
                Ok(bytes) => self.pending = bytes,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    return Err(std::io::ErrorKind::TimedOut.into());
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::BrokenPipe,
                        "the mock rig closed the port",
                    ));
                }
            }
        }
        let n = buf.len().min(self.pending.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }
}

impl std::io::Write for InProcessRig {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.to_rig.send(buf.to_vec()).map_err(|_| {
            std::io::Error::new(
                std::io::ErrorKind::BrokenPipe,
                "the mock rig closed the port",
            )
        })?;
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
