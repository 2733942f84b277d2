//! # brickplan-backend
//!
//! The server side of brickplan: the `brickplan` command-line tool ([`cli`])
//! and the REST server it starts with `brickplan serve` ([`server`]). Both are
//! thin layers that parse input, call `brickplan-shared`, and answer with the
//! same reports ([`ops`]). All file I/O, clocks, threads and the database live
//! here, never in the shared crate. The CLI takes file paths and flags and
//! answers JSON or text on stdout (or a file) and an exit code; the server
//! takes HTTP requests and answers JSON.

pub mod budget;
pub mod cli;
pub mod eval;
pub mod io;
pub mod ops;
pub mod server;
pub mod train;
