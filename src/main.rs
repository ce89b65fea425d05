fn main() -> std::process::ExitCode {
    sph2d::cli::main()
}
