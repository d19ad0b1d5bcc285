//! The `gearsynth` command line: a thin shell over the library stages.

fn main() {
    // Behave like other command-line tools when the reader of stdout goes away
    // (`gearsynth inspect f.h5 | head`): end quietly instead of panicking on EPIPE.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(gearsynth::cli::main());
}
