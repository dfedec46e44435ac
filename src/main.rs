//! `servoscope`: the command line over the engine and the block library.

mod args;
mod commands;
mod values;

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
    let cli = args::Cli::try_parse().unwrap_or_else(|e| {
        // A value that does not parse (`--set beta`) gets the one-line error of any other
        // bad input; help, version and usage errors are clap's.
        if e.kind() != clap::error::ErrorKind::ValueValidation {
            e.exit()
        }
        let text = e.to_string();
        let line = text.lines().next().unwrap_or_default();
        eprintln!("servoscope: {line}");
        std::process::exit(1);
    });
    if let Err(e) = commands::dispatch(cli) {
        let line = e.to_string().replace('\n', " ");
        eprintln!("servoscope: error: {line}");
        std::process::exit(1);
    }
}
