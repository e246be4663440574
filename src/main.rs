use std::process::ExitCode;

fn main() -> ExitCode {
    motion_atlas::cli::main()
}
