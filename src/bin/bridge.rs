//! `bridge`: one host's end of the Zenoh bridge as its own executable (the same as
//! `testbench bridge`; `testbench run` starts it from beside itself on the plant's host).

use clap::Parser;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "bridge", version, about, long_about)]
struct Cli {
    #[command(flatten)]
    args: testbench::bridge_cli::BridgeArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match testbench::bridge_cli::run(&cli.args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("bridge: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
