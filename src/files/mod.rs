//! The files tprf writes and reads, each through one door: every output through [`AtomicFile`]
//! (a temporary file with a random name beside the target, created exclusively, synced, renamed
//! over the target, the folder synced), every input through [`read_input`] / [`open_input`]
//! (regular files only, reads bounded by a limit and by the file's own size).

mod atomic;
mod input;

pub use atomic::{
    AtomicFile, TEMPORARY_SUFFIX, WriteError, check_target, is_temporary_name,
    remove_unfinished_and_exit, write_atomically,
};
pub use input::{InputError, Opened, open_input, read_input};
