//! Physical constants and unit conversions shared by every part of the tool.

/// Speed of light in vacuum, metres per second (exact by the SI definition).
pub const SPEED_OF_LIGHT_M_PER_S: f64 = 299_792_458.0;

/// Optical path length (metres) travelled by light in `seconds`.
pub fn path_m_from_s(seconds: f64) -> f64 {
    seconds * SPEED_OF_LIGHT_M_PER_S
}

/// Time (seconds) light needs for an optical path of `metres`.
pub fn s_from_path_m(metres: f64) -> f64 {
    metres / SPEED_OF_LIGHT_M_PER_S
}

/// Human-readable size, for memory estimates in messages.
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_nanosecond_is_about_thirty_centimetres() {
        assert!((path_m_from_s(1e-9) - 0.299_792_458).abs() < 1e-15);
        assert_eq!(s_from_path_m(299_792_458.0), 1.0);
    }

    #[test]
    fn bytes_are_shown_with_binary_prefixes() {
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(3 * 1024 * 1024), "3.0 MiB");
    }
}
