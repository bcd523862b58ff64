//! Writing captures in other tools' formats: a sigrok session (`.sr`, [`sigrok_sr`]) that
//! `sigrok-cli -i` and PulseView open, and sigrok's CSV layout ([`sigrok_csv`]).

pub mod sigrok_csv;
pub mod sigrok_sr;
