//! What a panic does on the board: stop the pulse outputs and hold the laser pin low (the same
//! path as an opening interlock), then wait for the hardware watchdog, which is no longer fed, to
//! reset the chip.

use core::panic::PanicInfo;

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    // Before the PIO and GPIO blocks are out of reset (a panic during clock setup) the outputs
    // are still inputs with pull-downs, and those blocks must not be touched.
    // Safety: a read of the reset controller's status.
    let done = unsafe { (*rp2040_hal::pac::RESETS::ptr()).reset_done().read() };
    if done.pio0().bit_is_set() && done.io_bank0().bit_is_set() {
        crate::interlock::kill_outputs();
    }
    loop {
        cortex_m::asm::nop();
    }
}
