//! The `strata` binary: the native window, or a headless command (see `strata --help`).
//! On wasm32 this is the web app's entry point.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    use clap::Parser;
    use strata::cli::{Cli, run};
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,strata=info")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        None => cli.world.density().and_then(|density| {
            strata::app::run_window(strata::scene::SceneOptions { density, ..Default::default() }).map_err(strata::cli::CliError::Window)
        }),
        Some(_) => run(&cli),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("strata: error: {e}");
            std::process::ExitCode::from(e.exit_code())
        }
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {
    strata::web::start();
}
