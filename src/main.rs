//! The `radiosity` command line: a thin shell over the library.

#![deny(unsafe_code)]

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A reader that stopped reading (`| head`) asked for no more: fail quietly.
            let closed = e
                .downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe);
            if !closed && !cli::already_reported(&e) {
                eprintln!("error: {e:#}");
            }
            ExitCode::FAILURE
        }
    }
}
