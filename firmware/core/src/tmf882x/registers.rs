//! TMF882x register addresses, commands and bit masks. Each value here appears in the ams
//! open-source host driver (tmf8828.c and the register header of the ams TMF8828 Arduino driver,
//! which serves the TMF8820/21 as well); nothing in this file is inferred. The sub-packet layout
//! is that driver's histogram read: 4 + 3 + 128 bytes from CONFIG_RESULT.

/// Default 7-bit I2C address.
pub const I2C_ADDRESS: u8 = 0x41;

/// ENABLE: bit 0 PON (power on), bit 6 CPU ready (read-only), bit 7 CPU reset.
pub const ENABLE: u8 = 0xE0;
pub const ENABLE_PON: u8 = 0x01;
pub const ENABLE_CPU_READY: u8 = 0x40;

/// INT_STATUS: write 1s to clear the bits read.
pub const INT_STATUS: u8 = 0xE1;
/// INT_ENAB: interrupt enables, same bit layout as INT_STATUS.
pub const INT_ENAB: u8 = 0xE2;
/// Interrupt bits: a measurement result is ready.
pub const INT_RESULT: u8 = 0x02;
/// Interrupt bits: a raw histogram sub-packet is ready.
pub const INT_RAW_HISTOGRAM: u8 = 0x08;

/// ID (6 bits) and REVID (3 bits).
pub const ID: u8 = 0xE3;
pub const REVID: u8 = 0xE4;

/// APPID: which application runs (read 4 bytes for id, major, minor, patch).
pub const APPID: u8 = 0x00;
pub const APPID_BOOTLOADER: u8 = 0x80;
pub const APPID_MEASUREMENT: u8 = 0x03;

/// CMD_STAT: commands are written here, status read back.
pub const CMD_STAT: u8 = 0x08;

/// Bootloader commands (written as `cmd, len, data.., checksum` to CMD_STAT) and status.
pub const BL_CMD_OK: u8 = 0x00;
pub const BL_RAMREMAP_RESET: u8 = 0x11;
pub const BL_W_RAM: u8 = 0x41;
pub const BL_ADDR_RAM: u8 = 0x43;
/// Largest data payload of one W_RAM command.
pub const BL_MAX_CHUNK: usize = 128;

/// Application commands and status.
pub const STAT_OK: u8 = 0x00;
pub const STAT_ACCEPTED: u8 = 0x01;
pub const CMD_MEASURE: u8 = 0x10;
pub const CMD_WRITE_CONFIG_PAGE: u8 = 0x15;
pub const CMD_LOAD_CONFIG_PAGE_COMMON: u8 = 0x16;
pub const CMD_STOP: u8 = 0xFF;

/// CONFIG_RESULT: first byte of the page window; after a load command it holds the page's id.
pub const CONFIG_RESULT: u8 = 0x20;
/// Common config page fields.
pub const PERIOD_MS_LSB: u8 = 0x24;
pub const SPAD_MAP_ID: u8 = 0x34;
pub const HIST_DUMP: u8 = 0x39;
pub const HIST_DUMP_RAW: u8 = 0x01;

/// A raw histogram sub-packet, read from CONFIG_RESULT: a 4-byte header whose first byte has
/// bit 7 set, then sub-packet number (0x24), payload size (0x25), config index (0x26) and
/// 128 payload bytes from 0x27.
pub const SUBPACKET_LEN: usize = 4 + 3 + 128;
pub const SUBPACKET_HEADER_FLAG: u8 = 0x80;
pub const SUBPACKET_NUMBER_OFFSET: usize = 4;
pub const SUBPACKET_PAYLOAD_OFFSET: usize = 7;
