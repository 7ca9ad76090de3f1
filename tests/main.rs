//! Integration tests: the real `planner` binary driven as a user drives it.

mod bad_input;
mod barn;
mod bench;
mod classes;
mod docs;
mod drive;
mod global;
mod laser;
mod live;
mod outcomes;
mod python_bus;
mod record;
mod rosmap;
mod stack;
mod suite;
mod verify;
