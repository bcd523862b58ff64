//! The laser and trigger outputs: one PIO program, run by two state machines of PIO0 started in
//! the same cycle (laser on SM0, trigger on SM1), each making a delayed train of high/low phases
//! from four words in its TX FIFO. Before every laser pulse the program tests the interlock pin
//! (`jmp pin`), so no pulse starts with the interlock open even if the CPU is busy; the
//! interlock's edge interrupt also stops both machines mid-pulse (see `interlock.rs`).
//!
//! Between bursts the pulser keeps its own hold-off on the hardware timer: after a burst's last
//! pulse the program spends a full period low before it takes the next burst, and after a burst
//! is cut short the next may not start until one of its periods has passed since the cut. The
//! core's hold-off works on its estimate of pulse times, which lags the real ones by the CPU time
//! between reading the clock and starting the machines; this one works on what was really made.

use rp2040_hal as hal;

use hal::pac;
use hal::pio::{
    PIO, PIOBuilder, PinDir, Running, SM0, SM1, StateMachine, StateMachineGroup2, Stopped, Tx,
    UninitStateMachine,
};
use pio::{
    Instruction, InstructionOperands, JmpCondition, MovDestination, MovOperation, MovSource,
};
use tprf_firmware_core::pulse_timing::{CycleModel, Train, laser_train, trigger_train};
use tprf_firmware_core::{Burst, Instant, PulseOutput};

/// The program's cycle accounting at the PIO's 125 MHz (clock divider 1): a high phase is its
/// counter + 2 cycles (`mov y, isr side 1` and the last `jmp y--`), the rest of the period its
/// low counter + 4 (`mov y, osr side 0`, the last `jmp y--`, `jmp x--`, `jmp pin`).
pub const CYCLES: CycleModel = CycleModel {
    ns_per_cycle: 8,
    high_overhead: 2,
    low_overhead: 4,
};

/// Cycles from enabling a machine to its first rising edge besides the delay counter: the four
/// `pull`s, three `mov`s, the last `jmp y--` of the delay and `jmp pin`.
const START_CYCLES: u64 = 9;

type LaserSm = (pac::PIO0, SM0);
type TriggerSm = (pac::PIO0, SM1);

enum Machines {
    Stopped(StateMachineGroup2<pac::PIO0, SM0, SM1, Stopped>),
    Running(StateMachineGroup2<pac::PIO0, SM0, SM1, Running>),
}

pub struct PioPulser {
    machines: Option<Machines>,
    laser_tx: Tx<LaserSm>,
    trigger_tx: Tx<TriggerSm>,
    start: u8,
    laser_pin: u8,
    trigger_pin: u8,
    timer: hal::Timer,
    /// Timer reading (µs) before which no burst may start, and the period (µs, rounded up) of
    /// the last burst started.
    hold_until_us: u64,
    last_period_us: u64,
}

impl PioPulser {
    /// Installs the program and configures both machines (side-set on `laser_pin` and
    /// `trigger_pin`, which must be in the PIO0 function, `jmp pin` on `interlock_pin`).
    pub fn new(
        pio: &mut PIO<pac::PIO0>,
        sm0: UninitStateMachine<LaserSm>,
        sm1: UninitStateMachine<TriggerSm>,
        laser_pin: u8,
        trigger_pin: u8,
        interlock_pin: u8,
        timer: hal::Timer,
    ) -> Self {
        // Words in: delay, count - 1, high, low (the low word stays in the OSR for the burst).
        let program = pio::pio_asm!(
            ".side_set 1 opt",
            ".wrap_target",
            "start:",
            "    pull block          side 0",
            "    mov y, osr",
            "delay:",
            "    jmp y-- delay",
            "    pull block",
            "    mov x, osr",
            "    pull block",
            "    mov isr, osr",
            "    pull block",
            "pulse:",
            "    jmp pin fire",
            "    jmp start           side 0",
            "fire:",
            "    mov y, isr          side 1",
            "high:",
            "    jmp y-- high",
            "    mov y, osr          side 0",
            "low:",
            "    jmp y-- low",
            "    jmp x-- pulse",
            ".wrap",
        );
        let installed = pio
            .install(&program.program)
            .expect("PIO0 has room for 15 instructions");
        let start = installed.wrap_target();
        // Safety: both machines run the same read-only program; it is never uninstalled.
        let shared = unsafe { installed.share() };
        let (mut laser, _, laser_tx) = PIOBuilder::from_installed_program(installed)
            .side_set_pin_base(laser_pin)
            .jmp_pin(interlock_pin)
            .clock_divisor_fixed_point(1, 0)
            .build(sm0);
        let (mut trigger, _, trigger_tx) = PIOBuilder::from_installed_program(shared)
            .side_set_pin_base(trigger_pin)
            .jmp_pin(interlock_pin)
            .clock_divisor_fixed_point(1, 0)
            .build(sm1);
        laser.set_pindirs([(laser_pin, PinDir::Output)]);
        trigger.set_pindirs([(trigger_pin, PinDir::Output)]);
        let mut pulser = PioPulser {
            machines: Some(Machines::Stopped(laser.with(trigger))),
            laser_tx,
            trigger_tx,
            start,
            laser_pin,
            trigger_pin,
            timer,
            hold_until_us: 0,
            last_period_us: 0,
        };
        pulser.park();
        pulser
    }

    /// Stops both machines (if running), drives both outputs low and points both at the start.
    fn park(&mut self) {
        let group = match self.machines.take() {
            Some(Machines::Running(g)) => g.stop(),
            Some(Machines::Stopped(g)) => g,
            None => unreachable!("machines are always put back"),
        };
        let (mut laser, mut trigger) = group.free();
        for sm in [&mut laser as &mut dyn Park, &mut trigger] {
            sm.park(self.start);
        }
        self.machines = Some(Machines::Stopped(laser.with(trigger)));
    }

    fn now_us(&self) -> u64 {
        self.timer.get_counter().ticks()
    }

    fn load(tx: &mut Tx<impl hal::pio::ValidStateMachine>, train: &Train) {
        for word in [train.delay, train.count_minus_one, train.high, train.low] {
            // Parked machines have empty FIFOs of 4 words: these writes cannot fail.
            let _ = tx.write(word);
        }
    }
}

/// What parking needs of one stopped machine, whichever index it has.
trait Park {
    fn park(&mut self, start: u8);
}

impl<SM: hal::pio::ValidStateMachine> Park for StateMachine<SM, Stopped> {
    fn park(&mut self, start: u8) {
        // `nop side 0`: the output low now, whatever phase the machine was stopped in.
        self.exec_instruction(Instruction {
            operands: InstructionOperands::MOV {
                destination: MovDestination::Y,
                op: MovOperation::None,
                source: MovSource::Y,
            },
            delay: 0,
            side_set: Some(0),
        });
        self.exec_instruction(Instruction {
            operands: InstructionOperands::JMP {
                condition: JmpCondition::Always,
                address: start,
            },
            delay: 0,
            side_set: None,
        });
        self.clear_fifos();
    }
}

impl PulseOutput for PioPulser {
    fn start(&mut self, burst: &Burst, _now: Instant) {
        self.park();
        crate::interlock::release_outputs(
            self.laser_pin,
            self.trigger_pin,
            burst.trigger.active_high,
        );
        let laser = laser_train(burst, &CYCLES);
        // The machine is busy until a full period after its last rising edge (1 µs margin).
        let ns = CYCLES.ns_per_cycle as u64;
        let period_cycles = laser.period_cycles(&CYCLES);
        let busy_cycles =
            START_CYCLES + laser.delay as u64 + (laser.count_minus_one as u64 + 1) * period_cycles;
        self.last_period_us = (period_cycles * ns).div_ceil(1_000) + 1;
        self.hold_until_us = self.now_us() + (busy_cycles * ns).div_ceil(1_000) + 1;
        Self::load(&mut self.laser_tx, &laser);
        if let Some(t) = trigger_train(burst, &CYCLES) {
            Self::load(&mut self.trigger_tx, &t);
        }
        // Both machines leave `pull block` in the same cycle: the trigger's lead is exact.
        if let Some(Machines::Stopped(g)) = self.machines.take() {
            self.machines = Some(Machines::Running(g.sync().start()));
        }
    }

    fn stop(&mut self, _now: Instant) {
        self.park();
        // Cut short: the last real pulse was at most now; the next waits one period from here.
        let cut = self.now_us() + self.last_period_us;
        self.hold_until_us = self.hold_until_us.min(cut);
    }

    fn ready(&mut self) -> bool {
        self.now_us() >= self.hold_until_us
    }

    fn trigger_configured(&mut self, trigger: &tprf_protocol::TriggerConfig) {
        crate::interlock::set_trigger_polarity(self.trigger_pin, trigger.active_high);
    }
}
