//! Live captures from devices that stream lines of text rather than answer queries: the bytes
//! of a transport cut into bounded lines ([`lines`]), and the ams TMF882x Arduino text stream
//! recorded frame by frame into a histogram capture ([`tmf882x_text`]); and the histogram frames
//! of tprf's own rig, in its binary protocol ([`tprf_rig`]); why either stopped ([`stop`]).

pub mod lines;
pub mod stop;
pub mod tmf882x_text;
pub mod tprf_rig;
