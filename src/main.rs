//! The `ribbon` binary: the command line of the library (`ribbon::main`,
//! in `cli`).

fn main() -> std::process::ExitCode {
    ribbon::main()
}
