//! `pucker-analyze`: see `pucker-analyze --help`.

use clap::Parser;

fn main() {
    let cli = pucker_analyze::cli::Cli::parse();
    match pucker_analyze::cli::run(cli) {
        Ok(text) => println!("{text}"),
        Err(e) => {
            eprintln!("pucker-analyze: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
