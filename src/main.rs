fn main() -> std::process::ExitCode {
    helmsman::cli::main()
}
