//! End-to-end tests across brickplan crates live in `tests/tests/`.
