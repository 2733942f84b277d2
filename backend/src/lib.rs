//! # brickplan-backend
//!
//! The server side of brickplan. For now: the `brickplan` command-line tool
//! ([`cli`]), a thin layer that reads files, calls `brickplan-shared`, and
//! prints results. All file I/O and all clocks live here, never in the shared
//! crate. Input enters as file paths and flags; output leaves as JSON or text
//! on stdout (or a file) and an exit code.

pub mod budget;
pub mod cli;
pub mod eval;
pub mod io;
