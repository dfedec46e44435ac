//! `servoscope`: the command line over the engine and the block library.

mod args;
mod commands;

use clap::Parser;

fn main() {
    // A panic is a bug, but the user still gets one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        // A reader that closed the pipe (`servoscope check m.ron | head`) wants no more.
        if msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        let at = info
            .location()
            .map(|l| format!(" ({}:{})", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("servoscope: internal error: {msg}{at}; please report it");
    }));
    let cli = args::Cli::parse();
    if let Err(e) = commands::dispatch(cli) {
        let line = e.to_string().replace('\n', " ");
        eprintln!("servoscope: error: {line}");
        std::process::exit(1);
    }
}
