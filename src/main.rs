//! The `strata` binary: the native window, or a headless command (see `strata --help`).
//! On wasm32 this is the web app's entry point.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    use clap::Parser;
    use strata::cli::{Cli, run};
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,strata=info")).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        None => window(&cli),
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

/// The window, on the world file `--world` names (made on its first save when missing).
#[cfg(not(target_arch = "wasm32"))]
fn window(cli: &strata::cli::Cli) -> Result<(), strata::cli::CliError> {
    use strata::save::SavedMarks;
    use strata::save::file::DiskStorage;
    let file = match &cli.world_file {
        Some(path) if path.exists() => Some(cli.world.open(path)?),
        _ => None,
    };
    let saved = file.as_ref().map(SavedMarks::of_file);
    let density = file.as_ref().map_or_else(|| cli.world.density(), |f| Ok(f.header.params))?;
    let storage = DiskStorage::new(cli.world_file.clone(), saved.unwrap_or_default());
    let options = strata::scene::SceneOptions { density, world: file, ..Default::default() };
    strata::app::run_window(options, storage).map_err(strata::cli::CliError::Window)
}

#[cfg(target_arch = "wasm32")]
fn main() {
    strata::web::start();
}
