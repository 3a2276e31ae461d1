fn main() -> std::process::ExitCode {
    bunkerlab::cli::main()
}
