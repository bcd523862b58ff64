//! What a scope sends back, in one place: the preamble (how to read the codes), the sample
//! encodings, each vendor's code-to-volts formula, and the decoded [`Waveform`].

use serde::{Deserialize, Serialize};

/// How one sample is laid out in the raw bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleEncoding {
    /// One unsigned byte (Rigol and Keysight BYTE).
    U8,
    /// One signed byte (Siglent X-E, Tektronix RIBinary width 1).
    I8,
    /// Two bytes, signed, most significant first (Tektronix RIBinary width 2).
    I16Be,
    /// Two bytes, unsigned, least significant first (Rigol WORD).
    U16Le,
    /// Four bytes, an IEEE 754 single-precision value, least significant first: the values
    /// themselves, not codes (sigrok's analog samples, in imported captures).
    F32Le,
}

impl SampleEncoding {
    pub fn bytes_per_sample(self) -> usize {
        match self {
            SampleEncoding::U8 | SampleEncoding::I8 => 1,
            SampleEncoding::I16Be | SampleEncoding::U16Le => 2,
            SampleEncoding::F32Le => 4,
        }
    }

    /// The integer code of sample `i` of `raw`; `raw` must hold it. A float sample has no code:
    /// its value rounded towards zero stands in.
    #[inline]
    pub fn code(self, raw: &[u8], i: usize) -> i32 {
        match self {
            SampleEncoding::U8 => i32::from(raw[i]),
            SampleEncoding::I8 => i32::from(raw[i] as i8),
            SampleEncoding::I16Be => i32::from(i16::from_be_bytes([raw[2 * i], raw[2 * i + 1]])),
            SampleEncoding::U16Le => i32::from(u16::from_le_bytes([raw[2 * i], raw[2 * i + 1]])),
            SampleEncoding::F32Le => float_sample(raw, i) as i32,
        }
    }
}

/// Each vendor's formula from a sample code to volts, with the preamble's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "vendor", rename_all = "snake_case")]
pub enum VoltsFormula {
    /// Rigol DS1000Z: volts = (code - yorigin - yreference) * yincrement.
    Rigol {
        y_increment: f64,
        y_origin: f64,
        y_reference: f64,
    },
    /// Keysight InfiniiVision: volts = (code - yreference) * yincrement + yorigin.
    Keysight {
        y_increment: f64,
        y_origin: f64,
        y_reference: f64,
    },
    /// Siglent SDS X-E: volts = code * vdiv / 25 - offset, code a signed byte.
    Siglent { volts_per_div: f64, offset_v: f64 },
    /// Tektronix: value = (code - YOFf) * YMUlt + YZEro.
    Tektronix {
        y_mult: f64,
        y_off: f64,
        y_zero: f64,
    },
    /// The samples are the values (float samples of an imported capture).
    Direct,
}

/// Sample `i` of float32 little-endian `raw`; `raw` must hold it.
#[inline]
fn float_sample(raw: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([raw[4 * i], raw[4 * i + 1], raw[4 * i + 2], raw[4 * i + 3]])
}

/// Codes per vertical division on a Siglent X-E (the screen's 8 divisions span 200 codes).
pub const SIGLENT_CODES_PER_DIV: f64 = 25.0;

impl VoltsFormula {
    #[inline]
    pub fn volts(&self, code: f64) -> f64 {
        match *self {
            VoltsFormula::Rigol {
                y_increment,
                y_origin,
                y_reference,
            } => (code - y_origin - y_reference) * y_increment,
            VoltsFormula::Keysight {
                y_increment,
                y_origin,
                y_reference,
            } => (code - y_reference) * y_increment + y_origin,
            VoltsFormula::Siglent {
                volts_per_div,
                offset_v,
            } => code * volts_per_div / SIGLENT_CODES_PER_DIV - offset_v,
            VoltsFormula::Tektronix {
                y_mult,
                y_off,
                y_zero,
            } => (code - y_off) * y_mult + y_zero,
            VoltsFormula::Direct => code,
        }
    }

    /// The code whose volts are nearest `volts` (the inverse, for the mock instruments),
    /// before clamping to the encoding's range.
    pub fn code_for(&self, volts: f64) -> f64 {
        match *self {
            VoltsFormula::Rigol {
                y_increment,
                y_origin,
                y_reference,
            } => volts / y_increment + y_origin + y_reference,
            VoltsFormula::Keysight {
                y_increment,
                y_origin,
                y_reference,
            } => (volts - y_origin) / y_increment + y_reference,
            VoltsFormula::Siglent {
                volts_per_div,
                offset_v,
            } => (volts + offset_v) * SIGLENT_CODES_PER_DIV / volts_per_div,
            VoltsFormula::Tektronix {
                y_mult,
                y_off,
                y_zero,
            } => (volts - y_zero) / y_mult + y_off,
            VoltsFormula::Direct => volts,
        }
    }
}

/// How to read a waveform: what a preamble (or its vendor's equivalent) says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preamble {
    pub points: usize,
    pub encoding: SampleEncoding,
    /// Time of sample 0 relative to the trigger, and the sample interval.
    pub t0_s: f64,
    pub dt_s: f64,
    pub formula: VoltsFormula,
    pub units: String,
    /// The preamble text as the instrument sent it.
    pub text: String,
}

/// Most points a preamble may announce: above any scope's memory (Rigol DS1000Z: 24 M).
pub const MAX_POINTS: usize = 200_000_000;

/// One acquired record: times, volts, and the instrument's own bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Waveform {
    pub channel: u8,
    pub t0_s: f64,
    pub dt_s: f64,
    /// Decoded values in `units` (f32: 8- and 16-bit codes lose nothing at 24 bits of mantissa).
    #[serde(skip)]
    pub volts: Vec<f32>,
    /// The sample bytes exactly as the instrument sent them (block payloads joined).
    #[serde(skip)]
    pub raw: Vec<u8>,
    pub encoding: SampleEncoding,
    pub formula: VoltsFormula,
    pub units: String,
    pub preamble_text: String,
}

impl Waveform {
    /// Decode `raw` with `preamble`'s encoding and formula.
    pub fn from_raw(channel: u8, preamble: &Preamble, raw: Vec<u8>) -> Result<Waveform, String> {
        let volts = decode_volts(&raw, preamble.encoding, &preamble.formula)?;
        Ok(Waveform {
            channel,
            t0_s: preamble.t0_s,
            dt_s: preamble.dt_s,
            volts,
            raw,
            encoding: preamble.encoding,
            formula: preamble.formula,
            units: preamble.units.clone(),
            preamble_text: preamble.text.clone(),
        })
    }

    pub fn len(&self) -> usize {
        self.volts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.volts.is_empty()
    }

    /// Time of sample `i`, seconds from the trigger.
    pub fn time_s(&self, i: usize) -> f64 {
        self.t0_s + i as f64 * self.dt_s
    }

    pub fn sample_rate_hz(&self) -> f64 {
        1.0 / self.dt_s
    }

    /// The integer code of every sample.
    pub fn codes(&self) -> impl Iterator<Item = i32> + '_ {
        (0..self.len()).map(|i| self.encoding.code(&self.raw, i))
    }
}

/// Codes to volts. One-byte encodings go through a 256-entry table built with the vendor's
/// formula, so every code gets exactly the formula's value and the loop is a lookup.
pub fn decode_volts(
    raw: &[u8],
    encoding: SampleEncoding,
    formula: &VoltsFormula,
) -> Result<Vec<f32>, String> {
    let mut volts = Vec::new();
    decode_volts_into(raw, encoding, formula, &mut volts)?;
    Ok(volts)
}

/// [`decode_volts`] into a buffer the caller keeps (cleared first), so a stream of records
/// reuses one allocation.
pub fn decode_volts_into(
    raw: &[u8],
    encoding: SampleEncoding,
    formula: &VoltsFormula,
    volts: &mut Vec<f32>,
) -> Result<(), String> {
    let width = encoding.bytes_per_sample();
    if raw.len() % width != 0 {
        return Err(format!(
            "{} bytes is not a whole number of {width}-byte samples",
            raw.len()
        ));
    }
    volts.clear();
    match encoding {
        SampleEncoding::U8 | SampleEncoding::I8 => {
            let mut table = [0f32; 256];
            for (byte, entry) in table.iter_mut().enumerate() {
                *entry = formula.volts(f64::from(encoding.code(&[byte as u8], 0))) as f32;
            }
            volts.extend(raw.iter().map(|&b| table[usize::from(b)]));
        }
        SampleEncoding::I16Be | SampleEncoding::U16Le => volts.extend(
            (0..raw.len() / 2).map(|i| formula.volts(f64::from(encoding.code(raw, i))) as f32),
        ),
        // Values, not codes: only the direct formula applies, and the bits are kept as they are.
        SampleEncoding::F32Le => {
            if *formula != VoltsFormula::Direct {
                return Err(
                    "float32 samples are values; only the direct formula reads them".into(),
                );
            }
            volts.extend((0..raw.len() / 4).map(|i| float_sample(raw, i)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_vendor_formula_matches_its_manual_and_inverts() {
        let rigol = VoltsFormula::Rigol {
            y_increment: 0.04,
            y_origin: 0.0,
            y_reference: 127.0,
        };
        assert!((rigol.volts(137.0) - 0.4).abs() < 1e-12);
        let keysight = VoltsFormula::Keysight {
            y_increment: 0.01,
            y_origin: -0.5,
            y_reference: 128.0,
        };
        assert!((keysight.volts(138.0) - -0.4).abs() < 1e-12);
        let siglent = VoltsFormula::Siglent {
            volts_per_div: 0.5,
            offset_v: 0.1,
        };
        assert!((siglent.volts(50.0) - 0.9).abs() < 1e-12);
        let tek = VoltsFormula::Tektronix {
            y_mult: 0.004,
            y_off: 10.0,
            y_zero: 0.2,
        };
        assert!((tek.volts(20.0) - 0.24).abs() < 1e-12);
        for f in [rigol, keysight, siglent, tek] {
            for code in [-100.0, 0.0, 37.0, 250.0] {
                assert!((f.code_for(f.volts(code)) - code).abs() < 1e-9, "{f:?}");
            }
        }
    }

    #[test]
    fn decoding_reads_each_encoding_and_refuses_a_split_sample() {
        let f = VoltsFormula::Tektronix {
            y_mult: 1.0,
            y_off: 0.0,
            y_zero: 0.0,
        };
        assert_eq!(
            decode_volts(&[0xff, 1], SampleEncoding::U8, &f).unwrap(),
            [255.0, 1.0]
        );
        assert_eq!(
            decode_volts(&[0xff, 1], SampleEncoding::I8, &f).unwrap(),
            [-1.0, 1.0]
        );
        assert_eq!(
            decode_volts(&[0xff, 0xfe], SampleEncoding::I16Be, &f).unwrap(),
            [-2.0]
        );
        assert_eq!(
            decode_volts(&[0x01, 0x02], SampleEncoding::U16Le, &f).unwrap(),
            [513.0]
        );
        assert!(decode_volts(&[1, 2, 3], SampleEncoding::I16Be, &f).is_err());
    }
}
