//! The interlock input and the fast path that acts on it without waiting for the main loop: the
//! input's falling edge interrupts the CPU, whose handler disables both PIO state machines and
//! forces the laser pin low through the GPIO output override. The core then sees the open
//! interlock at its next poll and disarms (the slow, bookkeeping path). Raw register access here
//! is deliberate: the handler must not wait for any lock the main loop might hold.

use rp2040_hal as hal;

use hal::pac;
use hal::pac::interrupt;
use tprf_firmware_core::Interlock;

use crate::board::{INTERLOCK_PIN, LASER_PIN};

/// Edge-low status bit of a GPIO in its INTR register (4 bits per GPIO: level low, level high,
/// edge low, edge high).
const fn edge_low_bit(pin: u8) -> u32 {
    1 << (4 * (pin as u32 % 8) + 2)
}

/// Reads the interlock pin: high (the loop closed, pulling it up to 3V3) is closed. The pin has a
/// pull-down, so a cut wire or unplugged connector reads open.
pub struct InterlockInput;

impl Interlock for InterlockInput {
    fn is_closed(&mut self) -> bool {
        // Safety: a read of the SIO input register has no side effect.
        let levels = unsafe { (*pac::SIO::ptr()).gpio_in().read().bits() };
        levels & (1 << INTERLOCK_PIN) != 0
    }
}

/// Stops the pulse state machines and holds the laser pin low, at once.
pub fn kill_outputs() {
    // Safety: single register writes; the PIO and pad state they set is what the pulser's next
    // `start` reconfigures anyway.
    unsafe {
        let pio = &*pac::PIO0::ptr();
        pio.ctrl()
            .modify(|r, w| w.sm_enable().bits(r.sm_enable().bits() & !0b11));
        let io = &*pac::IO_BANK0::ptr();
        io.gpio(LASER_PIN as usize)
            .gpio_ctrl()
            .modify(|_, w| w.outover().low());
    }
}

/// Gives the laser pin back to the PIO (after [`kill_outputs`]), and sets the trigger's polarity.
pub fn release_outputs(laser_pin: u8, trigger_pin: u8, trigger_active_high: bool) {
    // Safety: a single read-modify-write of the pin's own control register.
    unsafe {
        let io = &*pac::IO_BANK0::ptr();
        io.gpio(laser_pin as usize)
            .gpio_ctrl()
            .modify(|_, w| w.outover().normal());
    }
    set_trigger_polarity(trigger_pin, trigger_active_high);
}

/// An active-low trigger is the PIO's output inverted at the pad: idle high, pulses low.
pub fn set_trigger_polarity(trigger_pin: u8, active_high: bool) {
    // Safety: a single read-modify-write of the pin's own control register.
    unsafe {
        let io = &*pac::IO_BANK0::ptr();
        io.gpio(trigger_pin as usize).gpio_ctrl().modify(|_, w| {
            if active_high {
                w.outover().normal()
            } else {
                w.outover().invert()
            }
        });
    }
}

#[interrupt]
fn IO_IRQ_BANK0() {
    // Safety: the INTR register is write-1-to-clear; only this handler clears this bit.
    unsafe {
        let io = &*pac::IO_BANK0::ptr();
        let reg = io.intr(INTERLOCK_PIN as usize / 8);
        if reg.read().bits() & edge_low_bit(INTERLOCK_PIN) != 0 {
            reg.write(|w| w.bits(edge_low_bit(INTERLOCK_PIN)));
            kill_outputs();
        }
    }
}
