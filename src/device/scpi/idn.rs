//! The `*IDN?` reply: manufacturer, model, serial number, firmware, as IEEE 488.2 defines it.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    pub manufacturer: String,
    pub model: String,
    pub serial: String,
    pub firmware: String,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "an *IDN? reply has four comma-separated fields (maker,model,serial,firmware), got {reply:?}"
)]
pub struct IdentityError {
    pub reply: String,
}

impl Identity {
    /// Parse `MAKER,MODEL,SERIAL,FIRMWARE`. Some firmware puts commas in the last field, so
    /// everything after the third comma is the firmware.
    pub fn parse(reply: &str) -> Result<Identity, IdentityError> {
        let mut fields = reply.trim().splitn(4, ',').map(str::trim);
        match (fields.next(), fields.next(), fields.next(), fields.next()) {
            (Some(manufacturer), Some(model), Some(serial), Some(firmware))
                if !manufacturer.is_empty() && !model.is_empty() =>
            {
                Ok(Identity {
                    manufacturer: manufacturer.to_string(),
                    model: model.to_string(),
                    serial: serial.to_string(),
                    firmware: firmware.to_string(),
                })
            }
            _ => Err(IdentityError {
                reply: reply.to_string(),
            }),
        }
    }
}

impl std::fmt::Display for Identity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} (serial {}, firmware {})",
            self.manufacturer, self.model, self.serial, self.firmware
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_real_shaped_replies() {
        let id =
            Identity::parse("RIGOL TECHNOLOGIES,DS1054Z,DS1ZA000000000,00.04.04.SP4\n").unwrap();
        assert_eq!(id.manufacturer, "RIGOL TECHNOLOGIES");
        assert_eq!(id.model, "DS1054Z");
        assert_eq!(id.serial, "DS1ZA000000000");
        assert_eq!(id.firmware, "00.04.04.SP4");
        let id = Identity::parse("TEKTRONIX,MSO54,B0123,CF:91.1CT FV:1.2, extra").unwrap();
        assert_eq!(id.firmware, "CF:91.1CT FV:1.2, extra");
    }

    #[test]
    fn refuses_too_few_fields_or_an_empty_maker() {
        for bad in ["", "RIGOL", "A,B,C", ",DS1054Z,S,F", "\n"] {
            assert!(Identity::parse(bad).is_err(), "{bad:?}");
        }
    }
}
