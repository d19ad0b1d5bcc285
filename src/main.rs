//! The `gearsynth` command line: a thin shell over the library stages.

fn main() {
    std::process::exit(gearsynth::cli::main());
}
