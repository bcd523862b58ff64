//! Writing captures in other tools' formats: a sigrok session (`.sr`, [`sigrok_sr`]) that
//! `sigrok-cli -i` and PulseView open.

pub mod sigrok_sr;
