//! `pucker-simulate`: see `pucker-simulate --help`.

fn main() {
    let cli: pucker_simulate::cli::Cli = pucker_schema::parse_command_line(env!("CARGO_PKG_VERSION"));
    match pucker_simulate::cli::run(cli) {
        Ok(text) => println!("{text}"),
        Err(e) => {
            eprintln!("pucker-simulate: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
