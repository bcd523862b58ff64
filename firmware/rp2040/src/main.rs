//! tprf's pulser and sensor-bridge firmware on the Raspberry Pi Pico (RP2040). This file wires
//! the board to the board-independent core: clocks, the USB CDC-ACM serial port the host talks
//! to, the PIO pulse outputs, the interlock, the TMF882x on I2C0 and the hardware watchdog, then
//! runs the main loop (USB in, core poll, USB out). All rules (arming, limits, heartbeat) live in
//! `tprf-firmware-core`; nothing here decides whether a pulse may fire.
#![no_std]
#![no_main]

mod board;
mod interlock;
mod panic;
mod pulser;

use rp2040_hal as hal;

use embedded_hal::delay::DelayNs;
use embedded_hal::digital::OutputPin;
use hal::Clock;
use hal::fugit::{ExtU32, RateExtU32};
use hal::gpio::{FunctionI2C, FunctionPio0, Interrupt, PullUp};
use hal::pac;
use hal::pio::PIOExt;
use tprf_firmware_core::Firmware;
use tprf_firmware_core::tmf882x::{Tmf882x, registers};
use usb_device::class_prelude::UsbBusAllocator;
use usb_device::prelude::{StringDescriptors, UsbDeviceBuilder, UsbVidPid};
use usbd_serial::SerialPort;

use board::{HARDWARE_WATCHDOG_MS, I2C_HZ, INFO, QUEUE_FRAMES, XTAL_HZ};
use interlock::InterlockInput;
use pulser::PioPulser;

/// The second-stage bootloader for the Pico's W25Q080 flash, at the start of the image.
#[unsafe(link_section = ".boot2")]
#[used]
pub static BOOT2: [u8; 256] = rp2040_boot2::BOOT_LOADER_W25Q080;

// The TMF882x application image, when the build was given one (build.rs).
include!(concat!(env!("OUT_DIR"), "/sensor_image.rs"));

/// pid.codes' test VID/PID (0x1209/0x0001), for development only; the host matches the product
/// string. A released board needs its own PID (firmware/README.md).
const USB_VID_PID: UsbVidPid = UsbVidPid(0x1209, 0x0001);

#[hal::entry]
fn main() -> ! {
    let mut pac = pac::Peripherals::take().unwrap();
    let mut watchdog = hal::Watchdog::new(pac.WATCHDOG);
    let clocks = hal::clocks::init_clocks_and_plls(
        XTAL_HZ,
        pac.XOSC,
        pac.CLOCKS,
        pac.PLL_SYS,
        pac.PLL_USB,
        &mut pac.RESETS,
        &mut watchdog,
    )
    .ok()
    .unwrap();
    let mut timer = hal::Timer::new(pac.TIMER, &mut pac.RESETS, &clocks);
    let sio = hal::Sio::new(pac.SIO);
    let pins = hal::gpio::Pins::new(
        pac.IO_BANK0,
        pac.PADS_BANK0,
        sio.gpio_bank0,
        &mut pac.RESETS,
    );

    // Outputs first, so they are driven low by the PIO before anything else can happen.
    let laser = pins.gpio2.into_function::<FunctionPio0>();
    let trigger = pins.gpio3.into_function::<FunctionPio0>();
    // board.rs's pin numbers (which the PIO and the interrupt handler use) must be these pins.
    assert!(laser.id().num == board::LASER_PIN && trigger.id().num == board::TRIGGER_PIN);
    let (mut pio, sm0, sm1, _, _) = pac.PIO0.split(&mut pac.RESETS);
    let pulser = PioPulser::new(
        &mut pio,
        sm0,
        sm1,
        board::LASER_PIN,
        board::TRIGGER_PIN,
        board::INTERLOCK_PIN,
        timer,
    );

    let interlock_pin = pins.gpio6.into_pull_down_input();
    assert!(interlock_pin.id().num == board::INTERLOCK_PIN);
    interlock_pin.set_interrupt_enabled(Interrupt::EdgeLow, true);
    // Safety: the handler only touches registers no other code holds a lock on.
    unsafe { pac::NVIC::unmask(pac::Interrupt::IO_IRQ_BANK0) };

    let mut led = pins.gpio25.into_push_pull_output();
    assert!(led.id().num == board::LED_PIN);

    // The sensor: enable low long enough to discharge, then high; the ams driver waits 3 ms
    // and 1 ms for these.
    let mut sensor_enable = pins.gpio7.into_push_pull_output();
    assert!(sensor_enable.id().num == board::SENSOR_ENABLE_PIN);
    let _ = sensor_enable.set_low();
    timer.delay_ms(3);
    let _ = sensor_enable.set_high();
    timer.delay_ms(1);
    let sda = pins.gpio4.reconfigure::<FunctionI2C, PullUp>();
    let scl = pins.gpio5.reconfigure::<FunctionI2C, PullUp>();
    assert!(sda.id().num == board::SDA_PIN && scl.id().num == board::SCL_PIN);
    let i2c = hal::I2C::i2c0(
        pac.I2C0,
        sda,
        scl,
        I2C_HZ.Hz(),
        &mut pac.RESETS,
        clocks.system_clock.freq(),
    );
    let mut tmf = Tmf882x::new(i2c, timer, registers::I2C_ADDRESS);
    let image = SENSOR_IMAGE.map(|(bytes, _)| bytes);
    let load_address = SENSOR_IMAGE.map_or(0, |(_, at)| at);
    let sensor = match tmf
        .power_on()
        .and_then(|_| tmf.start_application(image, load_address))
    {
        Ok(()) => Some(tmf),
        // No sensor, or no image for it: a pulser-only board (Identify says so).
        Err(_) => None,
    };

    let usb_bus = UsbBusAllocator::new(hal::usb::UsbBus::new(
        pac.USBCTRL_REGS,
        pac.USBCTRL_DPRAM,
        clocks.usb_clock,
        true,
        &mut pac.RESETS,
    ));
    let mut serial = SerialPort::new(&usb_bus);
    let mut usb = UsbDeviceBuilder::new(&usb_bus, USB_VID_PID)
        .strings(&[StringDescriptors::default()
            .manufacturer("tprf")
            .product("tprf rig (RP2040)")
            .serial_number("0")])
        .unwrap()
        .device_class(usbd_serial::USB_CLASS_CDC)
        .build();

    let mut fw: Firmware<_, _, _, QUEUE_FRAMES> =
        Firmware::new(INFO, pulser, InterlockInput, sensor);

    watchdog.pause_on_debug(true);
    watchdog.start(HARDWARE_WATCHDOG_MS.millis());
    let mut rx = [0u8; 64];
    loop {
        watchdog.feed();
        let now = timer.get_counter().ticks() * 1_000;
        fw.poll(now);
        if usb.poll(&mut [&mut serial]) {
            if let Ok(n) = serial.read(&mut rx) {
                fw.receive(&rx[..n], now);
            }
        }
        fw.transmit(&mut |bytes: &[u8]| serial.write(bytes).unwrap_or(0));
        let _ = if fw.is_armed() {
            led.set_high()
        } else {
            led.set_low()
        };
    }
}
