//! `lf`: the command line of `lf_cli::main` (docs/scenarios.md, docs/real-robots.md).

fn main() -> std::process::ExitCode {
    lf_cli::main()
}
