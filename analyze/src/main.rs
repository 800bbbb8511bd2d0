//! `pucker-analyze`: see `pucker-analyze --help`.

fn main() {
    let cli = pucker_analyze::cli::parse();
    match pucker_analyze::cli::run(cli) {
        Ok(text) => println!("{text}"),
        Err(e) => {
            eprintln!("pucker-analyze: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
