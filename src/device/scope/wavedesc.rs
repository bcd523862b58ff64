//! The Siglent/LeCroy binary wave descriptor (`WAVEDESC`, 346 bytes) that `Cn:WF? DESC` returns:
//! the parser for the driver, with every field checked as untrusted input, and the encoder the
//! mock scope answers with, both on the one table of byte offsets below.
//!
//! The layout is the LeCroy template (`TEMPLATE?`/`TMPL?` on the scope returns it; the WaveAce
//! remote-control manual prints it). Siglent's SDS1000CML fills it as the template says: its
//! `VERTICAL_GAIN` is volts per code (0.008 at 0.2 V/div, i.e. vdiv / 25), numbers little endian
//! (`COMM_ORDER` 1). Newer Siglent generations (SDS2000X Plus and later, the `:WAVeform`
//! dialect) put volts per division there instead; which one a given X-E firmware does is not
//! published, so the driver checks the descriptor against `VDIV?`/`OFST?` once per connection
//! before it trusts it (see `siglent.rs`).

use super::fields::PreambleError;

/// Length of the descriptor block on the X-E (and every Siglent that sends one).
pub const WAVEDESC_LEN: usize = 346;

/// Longest time an offset or a record may span, in seconds (about four months).
const MAX_SECONDS: f64 = 1e7;

/// Byte offsets of the fields read or written, from the template.
mod at {
    pub const DESCRIPTOR_NAME: usize = 0;
    pub const TEMPLATE_NAME: usize = 16;
    pub const COMM_TYPE: usize = 32;
    pub const COMM_ORDER: usize = 34;
    pub const WAVE_DESCRIPTOR: usize = 36;
    pub const WAVE_ARRAY_1: usize = 60;
    pub const INSTRUMENT_NAME: usize = 76;
    pub const WAVE_ARRAY_COUNT: usize = 116;
    pub const PNTS_PER_SCREEN: usize = 120;
    pub const FIRST_VALID_PNT: usize = 124;
    pub const LAST_VALID_PNT: usize = 128;
    pub const FIRST_POINT: usize = 132;
    pub const SPARSING_FACTOR: usize = 136;
    pub const SUBARRAY_COUNT: usize = 144;
    pub const SWEEPS_PER_ACQ: usize = 148;
    pub const VERTICAL_GAIN: usize = 156;
    pub const VERTICAL_OFFSET: usize = 160;
    pub const MAX_VALUE: usize = 164;
    pub const MIN_VALUE: usize = 168;
    pub const NOMINAL_BITS: usize = 172;
    pub const NOM_SUBARRAY_COUNT: usize = 174;
    pub const HORIZ_INTERVAL: usize = 176;
    pub const HORIZ_OFFSET: usize = 180;
    pub const PIXEL_OFFSET: usize = 188;
    pub const VERTUNIT: usize = 196;
    pub const HORUNIT: usize = 244;
    pub const PROBE_ATT: usize = 328;
    pub const VERTICAL_VERNIER: usize = 336;
    pub const WAVE_SOURCE: usize = 344;
}

/// The fields a readout needs, as the descriptor gives them (in the descriptor's own widths:
/// the gain and the interval are f32 on the wire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveDesc {
    /// Points in the transmitted array (`WAVE_ARRAY_COUNT`, after `WFSU`).
    pub points: usize,
    /// Volts per code (`VERTICAL_GAIN`).
    pub vertical_gain: f32,
    /// Volts subtracted after the gain (`VERTICAL_OFFSET`): volts = gain * code - offset.
    pub vertical_offset: f32,
    /// Seconds between samples (`HORIZ_INTERVAL`).
    pub horiz_interval: f32,
    /// Seconds from the trigger to the first point (`HORIZ_OFFSET`).
    pub horiz_offset: f64,
    /// 1 to 4 (`WAVE_SOURCE` 0 to 3).
    pub channel: u8,
}

fn bad(field: &'static str, value: impl ToString, problem: &'static str) -> PreambleError {
    PreambleError::OutOfRange {
        field,
        value: value.to_string(),
        problem,
    }
}

/// Little- or big-endian reads at fixed offsets; `parse` has checked the length, so `get`
/// never fails, but a failure would be an error, not a panic.
struct Reader<'a> {
    bytes: &'a [u8],
    little: bool,
}

impl Reader<'_> {
    fn take<const N: usize>(
        &self,
        offset: usize,
        field: &'static str,
    ) -> Result<[u8; N], PreambleError> {
        self.bytes
            .get(offset..offset + N)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| {
                bad(
                    field,
                    self.bytes.len(),
                    "lies past the end of the descriptor",
                )
            })
    }
    fn u16(&self, offset: usize, field: &'static str) -> Result<u16, PreambleError> {
        let b = self.take::<2>(offset, field)?;
        Ok(if self.little {
            u16::from_le_bytes(b)
        } else {
            u16::from_be_bytes(b)
        })
    }
    fn i32(&self, offset: usize, field: &'static str) -> Result<i32, PreambleError> {
        let b = self.take::<4>(offset, field)?;
        Ok(if self.little {
            i32::from_le_bytes(b)
        } else {
            i32::from_be_bytes(b)
        })
    }
    fn f32(&self, offset: usize, field: &'static str) -> Result<f32, PreambleError> {
        let b = self.take::<4>(offset, field)?;
        Ok(if self.little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        })
    }
    fn f64(&self, offset: usize, field: &'static str) -> Result<f64, PreambleError> {
        let b = self.take::<8>(offset, field)?;
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }
}

/// Parse the descriptor of channel `channel`'s record, read after `WFSU SP,0,NP,0,FP,0` (every
/// point, from the first): anything else in it is refused, so a stale window, a descriptor of
/// another channel, a word-format record or a mangled block is an error naming the field,
/// never a wrong time axis or wrong volts.
pub fn parse(bytes: &[u8], channel: u8) -> Result<WaveDesc, PreambleError> {
    if bytes.len() < WAVEDESC_LEN {
        return Err(PreambleError::Missing {
            field: "WAVEDESC",
            count: bytes.len(),
            text: format!(
                "a {}-byte block; the descriptor is {WAVEDESC_LEN} bytes",
                bytes.len()
            ),
        });
    }
    if &bytes[at::DESCRIPTOR_NAME..at::DESCRIPTOR_NAME + 8] != b"WAVEDESC" {
        return Err(PreambleError::Unsupported {
            field: "DESCRIPTOR_NAME",
            value: String::from_utf8_lossy(&bytes[..16])
                .chars()
                .take(16)
                .collect(),
            hint: "a wave descriptor starts with WAVEDESC",
        });
    }
    // COMM_ORDER says how every number below is laid out: 0 HIFIRST, 1 LOFIRST. Read it both
    // ways round: it is one of the two small values in either order, or the block is not one.
    let order = [bytes[at::COMM_ORDER], bytes[at::COMM_ORDER + 1]];
    let little = match order {
        [1, 0] => true,
        [0, 1] | [0, 0] => false,
        _ => {
            return Err(bad(
                "COMM_ORDER",
                format!("{order:?}"),
                "must be 0 (HIFIRST) or 1 (LOFIRST)",
            ));
        }
    };
    let r = Reader { bytes, little };
    let comm_type = r.u16(at::COMM_TYPE, "COMM_TYPE")?;
    if comm_type != 0 {
        return Err(PreambleError::Unsupported {
            field: "COMM_TYPE",
            value: comm_type.to_string(),
            hint: "this driver reads byte records (COMM_TYPE 0); send CFMT DEF9,BYTE,BIN",
        });
    }
    let length = r.i32(at::WAVE_DESCRIPTOR, "WAVE_DESCRIPTOR")?;
    if usize::try_from(length).map_or(true, |n| n < WAVEDESC_LEN || n > bytes.len()) {
        return Err(bad(
            "WAVE_DESCRIPTOR",
            length,
            "must be from 346 to the block's length",
        ));
    }
    let count = r.i32(at::WAVE_ARRAY_COUNT, "WAVE_ARRAY_COUNT")?;
    let points = usize::try_from(count)
        .ok()
        .filter(|&n| (1..=super::MAX_POINTS).contains(&n))
        .ok_or_else(|| {
            bad(
                "WAVE_ARRAY_COUNT",
                count,
                "must be a point count from 1 to 200 000 000",
            )
        })?;
    // One byte a point: the array's length must say the same as the count.
    let array = r.i32(at::WAVE_ARRAY_1, "WAVE_ARRAY_1")?;
    if usize::try_from(array).ok() != Some(points) {
        return Err(bad(
            "WAVE_ARRAY_1",
            array,
            "must equal WAVE_ARRAY_COUNT for byte data",
        ));
    }
    let first = r.i32(at::FIRST_POINT, "FIRST_POINT")?;
    if first != 0 {
        return Err(bad(
            "FIRST_POINT",
            first,
            "must be 0: the descriptor describes a window, not the record",
        ));
    }
    let sparsing = r.i32(at::SPARSING_FACTOR, "SPARSING_FACTOR")?;
    if !(0..=1).contains(&sparsing) {
        return Err(bad(
            "SPARSING_FACTOR",
            sparsing,
            "must be 0 or 1: every point",
        ));
    }
    let vertical_gain = r.f32(at::VERTICAL_GAIN, "VERTICAL_GAIN")?;
    if !(vertical_gain.is_finite() && vertical_gain > 0.0) {
        return Err(bad("VERTICAL_GAIN", vertical_gain, "must be positive"));
    }
    let vertical_offset = r.f32(at::VERTICAL_OFFSET, "VERTICAL_OFFSET")?;
    if !vertical_offset.is_finite() {
        return Err(bad(
            "VERTICAL_OFFSET",
            vertical_offset,
            "must be a finite number",
        ));
    }
    let horiz_interval = r.f32(at::HORIZ_INTERVAL, "HORIZ_INTERVAL")?;
    if !(horiz_interval.is_finite() && horiz_interval > 0.0) {
        return Err(bad("HORIZ_INTERVAL", horiz_interval, "must be positive"));
    }
    let horiz_offset = r.f64(at::HORIZ_OFFSET, "HORIZ_OFFSET")?;
    // A bound far beyond any record (the X-E's slowest is 100 s/div over 14 divisions), so a
    // hostile offset or interval cannot make times that are finite but meaningless.
    let span = f64::from(horiz_interval) * points as f64;
    if !(horiz_offset.is_finite() && horiz_offset.abs() <= MAX_SECONDS && span <= MAX_SECONDS) {
        return Err(bad(
            "HORIZ_OFFSET",
            format!("{horiz_offset:e} s for a record of {span:e} s"),
            "must be a time within 10^7 s",
        ));
    }
    let source = r.u16(at::WAVE_SOURCE, "WAVE_SOURCE")?;
    let described = u8::try_from(source).ok().filter(|&s| s < 4).map(|s| s + 1);
    if described != Some(channel) {
        return Err(bad(
            "WAVE_SOURCE",
            source,
            "must be the channel asked for (0 is C1)",
        ));
    }
    Ok(WaveDesc {
        points,
        vertical_gain,
        vertical_offset,
        horiz_interval,
        horiz_offset,
        channel,
    })
}

/// The descriptor a Siglent X-E sends for a byte record of channel `desc.channel` (1 to 4),
/// little endian as the scope's ARM processor writes it; `model` is its `*IDN?` model.
/// Fields the readout does not use are filled as the template defines them (screen points,
/// valid range, units, one sweep, an 8-bit ADC's code range, probe 1).
/// `first_point` is the window's first point as `WFSU FP` set it (the driver always sends 0).
pub fn encode(desc: &WaveDesc, first_point: usize, model: &str) -> [u8; WAVEDESC_LEN] {
    let mut b = [0u8; WAVEDESC_LEN];
    let mut put =
        |offset: usize, bytes: &[u8]| b[offset..offset + bytes.len()].copy_from_slice(bytes);
    let count = i32::try_from(desc.points).unwrap_or(i32::MAX);
    put(at::DESCRIPTOR_NAME, b"WAVEDESC");
    put(at::TEMPLATE_NAME, b"WAVEACE");
    put(at::COMM_TYPE, &0u16.to_le_bytes());
    put(at::COMM_ORDER, &1u16.to_le_bytes());
    put(at::WAVE_DESCRIPTOR, &(WAVEDESC_LEN as i32).to_le_bytes());
    put(at::WAVE_ARRAY_1, &count.to_le_bytes());
    let name = model.as_bytes();
    put(at::INSTRUMENT_NAME, &name[..name.len().min(15)]);
    put(at::WAVE_ARRAY_COUNT, &count.to_le_bytes());
    put(at::PNTS_PER_SCREEN, &count.to_le_bytes());
    put(at::FIRST_VALID_PNT, &0i32.to_le_bytes());
    put(at::LAST_VALID_PNT, &(count - 1).to_le_bytes());
    put(
        at::FIRST_POINT,
        &i32::try_from(first_point).unwrap_or(i32::MAX).to_le_bytes(),
    );
    put(at::SPARSING_FACTOR, &1i32.to_le_bytes());
    put(at::SUBARRAY_COUNT, &1i32.to_le_bytes());
    put(at::SWEEPS_PER_ACQ, &1i32.to_le_bytes());
    put(at::VERTICAL_GAIN, &desc.vertical_gain.to_le_bytes());
    put(at::VERTICAL_OFFSET, &desc.vertical_offset.to_le_bytes());
    put(at::MAX_VALUE, &127f32.to_le_bytes());
    put(at::MIN_VALUE, &(-128f32).to_le_bytes());
    put(at::NOMINAL_BITS, &8u16.to_le_bytes());
    put(at::NOM_SUBARRAY_COUNT, &1u16.to_le_bytes());
    put(at::HORIZ_INTERVAL, &desc.horiz_interval.to_le_bytes());
    put(at::HORIZ_OFFSET, &desc.horiz_offset.to_le_bytes());
    put(at::PIXEL_OFFSET, &desc.horiz_offset.to_le_bytes());
    put(at::VERTUNIT, b"V");
    put(at::HORUNIT, b"S");
    put(at::PROBE_ATT, &1f32.to_le_bytes());
    put(at::VERTICAL_VERNIER, &1f32.to_le_bytes());
    put(
        at::WAVE_SOURCE,
        &u16::from(desc.channel.clamp(1, 4) - 1).to_le_bytes(),
    );
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A descriptor laid out by hand at the template's offsets, not through `encode`, so a
    /// wrong offset in the table above cannot hide behind the encoder agreeing with it.
    fn by_hand(little: bool) -> Vec<u8> {
        let mut b = vec![0u8; 346];
        b[..8].copy_from_slice(b"WAVEDESC");
        let w16 = |b: &mut Vec<u8>, o: usize, v: u16| {
            let x = if little {
                v.to_le_bytes()
            } else {
                v.to_be_bytes()
            };
            b[o..o + 2].copy_from_slice(&x)
        };
        let w32 = |b: &mut Vec<u8>, o: usize, v: [u8; 4], vb: [u8; 4]| {
            b[o..o + 4].copy_from_slice(if little { &v } else { &vb })
        };
        w16(&mut b, 32, 0);
        w16(&mut b, 34, if little { 1 } else { 0 });
        w32(&mut b, 36, 346i32.to_le_bytes(), 346i32.to_be_bytes());
        w32(&mut b, 60, 1400i32.to_le_bytes(), 1400i32.to_be_bytes());
        w32(&mut b, 116, 1400i32.to_le_bytes(), 1400i32.to_be_bytes());
        w32(&mut b, 156, 0.02f32.to_le_bytes(), 0.02f32.to_be_bytes());
        w32(
            &mut b,
            160,
            (-0.1f32).to_le_bytes(),
            (-0.1f32).to_be_bytes(),
        );
        w32(&mut b, 176, 1e-9f32.to_le_bytes(), 1e-9f32.to_be_bytes());
        let h = -7e-7f64;
        b[180..188].copy_from_slice(&if little {
            h.to_le_bytes()
        } else {
            h.to_be_bytes()
        });
        w16(&mut b, 344, 1);
        b
    }

    #[test]
    fn reads_the_fields_at_the_template_offsets_in_either_byte_order() {
        for little in [true, false] {
            let d = parse(&by_hand(little), 2).unwrap();
            assert_eq!(d.points, 1400);
            assert_eq!(d.vertical_gain, 0.02);
            assert_eq!(d.vertical_offset, -0.1);
            assert_eq!(d.horiz_interval, 1e-9);
            assert_eq!(d.horiz_offset, -7e-7);
            assert_eq!(d.channel, 2);
        }
    }

    #[test]
    fn the_encoder_writes_what_the_parser_reads() {
        let d = WaveDesc {
            points: 1_000_000,
            vertical_gain: 0.002,
            vertical_offset: 0.25,
            horiz_interval: 1e-9,
            horiz_offset: -7e-4,
            channel: 1,
        };
        let bytes = encode(&d, 0, "SDS1202X-E");
        assert_eq!(&bytes[76..86], b"SDS1202X-E");
        assert_eq!(parse(&bytes, 1).unwrap(), d);
        // A window that does not start at the first point is refused.
        assert!(
            parse(&encode(&d, 5, "SDS1202X-E"), 1)
                .unwrap_err()
                .to_string()
                .contains("FIRST_POINT")
        );
        // The same bytes as the hand layout for the shared fields.
        let hand = by_hand(true);
        for range in [0..8, 32..36] {
            assert_eq!(bytes[range.clone()], hand[range]);
        }
    }

    #[test]
    fn refuses_short_mangled_and_hostile_descriptors_naming_the_field() {
        let good = by_hand(true);
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (good[..345].to_vec(), "WAVEDESC"),
            (Vec::new(), "WAVEDESC"),
            (
                {
                    let mut b = good.clone();
                    b[0] = b'X';
                    b
                },
                "DESCRIPTOR_NAME",
            ),
            (
                {
                    let mut b = good.clone();
                    b[34] = 7;
                    b
                },
                "COMM_ORDER",
            ),
            (
                {
                    let mut b = good.clone();
                    b[32] = 1;
                    b
                },
                "COMM_TYPE",
            ),
            (
                {
                    let mut b = good.clone();
                    b[36..40].copy_from_slice(&4000i32.to_le_bytes());
                    b
                },
                "WAVE_DESCRIPTOR",
            ),
            (
                {
                    let mut b = good.clone();
                    b[36..40].copy_from_slice(&(-1i32).to_le_bytes());
                    b
                },
                "WAVE_DESCRIPTOR",
            ),
            (
                {
                    let mut b = good.clone();
                    b[116..120].copy_from_slice(&0i32.to_le_bytes());
                    b
                },
                "WAVE_ARRAY_COUNT",
            ),
            (
                {
                    let mut b = good.clone();
                    b[116..120].copy_from_slice(&i32::MAX.to_le_bytes());
                    b
                },
                "WAVE_ARRAY_COUNT",
            ),
            (
                {
                    let mut b = good.clone();
                    b[116..120].copy_from_slice(&(-5i32).to_le_bytes());
                    b
                },
                "WAVE_ARRAY_COUNT",
            ),
            (
                {
                    let mut b = good.clone();
                    b[60..64].copy_from_slice(&2800i32.to_le_bytes());
                    b
                },
                "WAVE_ARRAY_1",
            ),
            (
                {
                    let mut b = good.clone();
                    b[132..136].copy_from_slice(&90i32.to_le_bytes());
                    b
                },
                "FIRST_POINT",
            ),
            (
                {
                    let mut b = good.clone();
                    b[136..140].copy_from_slice(&160i32.to_le_bytes());
                    b
                },
                "SPARSING_FACTOR",
            ),
            (
                {
                    let mut b = good.clone();
                    b[156..160].copy_from_slice(&f32::NAN.to_le_bytes());
                    b
                },
                "VERTICAL_GAIN",
            ),
            (
                {
                    let mut b = good.clone();
                    b[156..160].copy_from_slice(&0f32.to_le_bytes());
                    b
                },
                "VERTICAL_GAIN",
            ),
            (
                {
                    let mut b = good.clone();
                    b[160..164].copy_from_slice(&f32::INFINITY.to_le_bytes());
                    b
                },
                "VERTICAL_OFFSET",
            ),
            (
                {
                    let mut b = good.clone();
                    b[176..180].copy_from_slice(&(-1e-9f32).to_le_bytes());
                    b
                },
                "HORIZ_INTERVAL",
            ),
            (
                {
                    let mut b = good.clone();
                    b[176..180].copy_from_slice(&1e30f32.to_le_bytes());
                    b
                },
                "HORIZ_OFFSET",
            ),
            (
                {
                    let mut b = good.clone();
                    b[180..188].copy_from_slice(&f64::MAX.to_le_bytes());
                    b
                },
                "HORIZ_OFFSET",
            ),
            (
                {
                    let mut b = good.clone();
                    b[180..188].copy_from_slice(&f64::NAN.to_le_bytes());
                    b
                },
                "HORIZ_OFFSET",
            ),
            (
                {
                    let mut b = good.clone();
                    b[344..346].copy_from_slice(&9u16.to_le_bytes());
                    b
                },
                "WAVE_SOURCE",
            ),
        ];
        for (bytes, field) in cases {
            let err = parse(&bytes, 2).unwrap_err();
            assert!(err.to_string().contains(field), "{field}: {err}");
        }
        // The right descriptor for another channel is refused too.
        assert!(
            parse(&good, 1)
                .unwrap_err()
                .to_string()
                .contains("WAVE_SOURCE")
        );
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_and_what_passes_is_usable(
            bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..400),
            channel in 0u8..6,
        ) {
            if let Ok(d) = parse(&bytes, channel) {
                proptest::prop_assert!(d.points >= 1 && d.horiz_interval > 0.0);
            }
        }

        #[test]
        fn single_byte_corruptions_of_a_good_descriptor_never_panic(at in 0usize..346, v in proptest::num::u8::ANY) {
            let mut b = by_hand(true);
            b[at] = v;
            let _ = parse(&b, 2);
        }
    }
}
