//! `pucker-analyze`: see `pucker-analyze --help`.

fn main() {
    let cli: pucker_analyze::cli::Cli = pucker_schema::parse_command_line(env!("CARGO_PKG_VERSION"));
    match pucker_analyze::cli::run(cli) {
        Ok(text) => println!("{text}"),
        Err(e) => {
            eprintln!("pucker-analyze: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
