//! The `strata` command: the native window, or a headless command (see `strata --help`).
//! Everything here is the command line's own (arguments, strokes files, benchmarks); the
//! terrain, the world and the app are the `strata` library's.

mod bench;
mod cli;
mod share;
mod strokes;

use clap::Parser;
use cli::{Cli, CliError, run};
use strata::save::file::{Autosaves, DiskStorage};

fn main() -> std::process::ExitCode {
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

/// The window, on the world file `--world` names (made on its first save when missing; an
/// autosave named there is recovered into the world it belongs to).
fn window(cli: &Cli) -> Result<(), CliError> {
    let file = match &cli.world_file {
        Some(path) if path.exists() => Some(cli.world.open(path)?),
        _ => None,
    };
    let density = file.as_ref().map_or_else(|| cli.world.density(), |f| Ok(f.header.params))?;
    let storage = DiskStorage::at_start(cli.world_file.clone(), file.as_ref(), Autosaves::for_this_session());
    let options = strata::scene::SceneOptions { density, world: file, ..Default::default() };
    strata::app::run_window(options, storage).map_err(CliError::Window)
}
