fn main() -> std::process::ExitCode {
    halfcar_host::cli::main()
}
