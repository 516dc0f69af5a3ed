fn main() -> std::process::ExitCode {
    // The command runs on a thread with the stack scripts may need (the main thread's is fixed).
    let command = std::thread::Builder::new()
        .name("helmsman".into())
        .stack_size(helmsman::script::limits::SCRIPT_STACK_BYTES)
        .spawn(helmsman::cli::main);
    match command.map(|t| t.join()) {
        Ok(Ok(code)) => code,
        // A panic has printed its message; exit as a panicking main thread would.
        Ok(Err(_)) => std::process::ExitCode::from(101),
        Err(e) => {
            eprintln!("helmsman: cannot start: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
