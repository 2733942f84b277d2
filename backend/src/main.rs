//! The `brickplan` command-line tool: `plan`, `check` and `stability`.
//! Exit codes: 0 success, 1 no plan / invalid plan, 2 bad input.

fn main() {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let code = brickplan_backend::cli::run(args, &mut std::io::stdout(), &mut std::io::stderr());
    std::process::exit(code);
}
