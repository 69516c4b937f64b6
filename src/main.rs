//! The `strata` binary: the native window, or a headless command (see `strata --help`).
//! On wasm32 this is the web app's entry point.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    use clap::Parser;
    use strata::cli::{Cli, run};
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,strata=info")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        None => cli
            .world
            .density()
            .map_err(|e| e.to_string())
            .and_then(|density| strata::app::run_window(strata::scene::SceneOptions { density, ..Default::default() })),
        Some(_) => run(&cli).map_err(|e| {
            eprintln!("strata: error: {e}");
            std::process::exit(e.exit_code());
        }),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("strata: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {
    strata::web::start();
}
