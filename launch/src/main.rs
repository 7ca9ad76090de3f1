//! `launch`: part of the process stack, which is not built yet (see the README's roadmap).

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!(
        "launch: the multi-process stack is not built yet; use `planner plan` for in-process runs"
    );
    ExitCode::from(1)
}
