//! Output files of the command line: checked before any work, written atomically, and failures
//! reported as one line that names the flag and the path.
//!
//! Rules every command that writes follows (`generate`, `merge`, `simulate --out/--plot/
//! --sensor-plot`, `stiffness --csv/--plot`):
//!
//! - an output is never one of the command's inputs (the same file through any path, symbolic
//!   or hard link: same device and inode), nor another output of the same command; `--force`
//!   does not lift this;
//! - an existing output is replaced only with `--force`;
//! - a missing output folder is created; one that cannot be created, or a folder that cannot be
//!   written, is bad input before any simulation;
//! - the file is written as `<out>.tmp-<pid>` (plus the extension again for images, whose
//!   encoder picks the format from it) and renamed to `<out>` when complete; any failure removes
//!   the temporary file;
//! - temporary files `<out>.tmp-<pid>` left by processes that no longer exist (a `kill -9`, a
//!   second Ctrl-C) are removed by the next run on the same output;
//! - a write that fails (read-only file system, no space, permissions) is an input error on the
//!   output flag (exit status 2) whose message names the path, and says "no space left on
//!   device" when the file system is full.
//!
//! This module does file-system work only; it holds no model code.

use std::path::{Path, PathBuf};

use crate::error::{Error, InputError, Result};

/// One output of a command: the flag that names it (for messages) and the path.
#[derive(Debug, Clone, Copy)]
pub struct Output<'a> {
    /// The command-line flag, e.g. `--out` or `--plot`.
    pub flag: &'a str,
    /// The path as given.
    pub path: &'a Path,
}

fn bad(flag: &str, problem: String) -> Error {
    Error::Input(InputError::new(flag, problem))
}

/// True when `a` and `b` are the same existing file (same device and inode, so symbolic and
/// hard links count), or the same path once their folders are resolved.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
        #[cfg(not(unix))]
        {
            let _ = (ma, mb);
        }
    }
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// `path` with its folder canonicalised (the file itself need not exist).
fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = path.canonicalize() {
        return Some(p);
    }
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(parent.canonicalize().ok()?.join(name))
}

/// The folder of `path` (`.` for a bare file name).
fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// True for outputs written through an image encoder that picks the format from the extension.
fn keeps_extension(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// The temporary name of `out` for process `pid`: `<out>.tmp-<pid>`, plus `.png` for PNGs.
pub fn temp_path_for(out: &Path, pid: u32) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp-{pid}"));
    if keeps_extension(out) {
        name.push(".png");
    }
    parent_of(out).join(name)
}

/// The temporary name of `out` for this process.
pub fn temp_path(out: &Path) -> PathBuf {
    temp_path_for(out, std::process::id())
}

/// Whether process `pid` exists on this machine (`kill(pid, 0)`; a process of another user
/// counts as alive).
fn process_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(p) = libc::pid_t::try_from(pid) else {
            return false;
        };
        if p <= 0 {
            return false;
        }
        // SAFETY: signal 0 performs the permission and existence checks only.
        let r = unsafe { libc::kill(p, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Remove the temporary files `<out>.tmp-<pid>` (and `<out>.tmp-<pid>.png`) of processes that
/// no longer exist; returns the paths removed. Files of live processes are left alone.
pub fn remove_stale_temps(out: &Path) -> Vec<PathBuf> {
    let Some(name) = out.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Vec::new();
    };
    let prefix = format!("{name}.tmp-");
    let dir = parent_of(out);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = file.strip_prefix(&prefix) else {
            continue;
        };
        let digits = rest.strip_suffix(".png").unwrap_or(rest);
        let Ok(pid) = digits.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || process_alive(pid) {
            continue;
        }
        let p = dir.join(&file);
        if std::fs::remove_file(&p).is_ok() {
            removed.push(p);
        }
    }
    removed
}

/// Check every output of a command before any work (see the module doc): not a folder, not an
/// input, not another output, not an existing file unless `force`, its folder created and
/// writable. Also removes stale temporary files of dead processes.
pub fn check_outputs(outputs: &[Output<'_>], inputs: &[&Path], force: bool) -> Result<()> {
    for (i, o) in outputs.iter().enumerate() {
        let name = o.path.display();
        if o.path.is_dir() {
            return Err(bad(o.flag, format!("{name} is a directory")));
        }
        if o.path.file_name().is_none() {
            return Err(bad(o.flag, format!("{name} has no file name")));
        }
        for input in inputs {
            if same_file(o.path, input) {
                return Err(bad(
                    o.flag,
                    format!(
                        "{name} is also an input ({}): an output never replaces an input, choose \
                         another path",
                        input.display()
                    ),
                ));
            }
        }
        for other in &outputs[..i] {
            if same_file(o.path, other.path) {
                return Err(bad(
                    o.flag,
                    format!("{name} is also the output of {}", other.flag),
                ));
            }
        }
        if std::fs::symlink_metadata(o.path).is_ok() && !force {
            return Err(bad(
                o.flag,
                format!("{name} exists; pass --force to replace it"),
            ));
        }
        // A missing output folder (e.g. the git-ignored `out/` of a fresh clone) is created;
        // one that cannot be created is bad input.
        let parent = parent_of(o.path);
        if !parent.is_dir() {
            std::fs::create_dir_all(&parent).map_err(|e| {
                bad(
                    o.flag,
                    format!("cannot create directory {}: {e}", parent.display()),
                )
            })?;
        }
        remove_stale_temps(o.path);
        // Probe writability now so that a bad path fails before any simulation.
        let tmp = temp_path(o.path);
        std::fs::File::create(&tmp).map_err(|e| write_error(o.flag, o.path, Error::Io(e)))?;
        let _ = std::fs::remove_file(&tmp);
    }
    Ok(())
}

/// True when an error text or code says the file system is full (ENOSPC, or HDF5's report of
/// it, which quotes the C library's message).
fn is_no_space(e: &Error) -> bool {
    match e {
        Error::Io(io) => {
            io.kind() == std::io::ErrorKind::StorageFull
                || {
                    #[cfg(unix)]
                    {
                        io.raw_os_error() == Some(libc::ENOSPC)
                    }
                    #[cfg(not(unix))]
                    {
                        false
                    }
                }
                || io.to_string().contains("No space left")
        }
        Error::Hdf5(s) => s.contains("No space left") || s.contains("errno = 28"),
        _ => false,
    }
}

/// Turn a failure while writing output `path` (named by `flag`) into one line on that flag:
/// an input error (exit status 2) "cannot write PATH: no space left on device" or
/// "cannot write PATH: REASON". Input, numerical and interrupt errors pass unchanged.
pub fn write_error(flag: &str, path: &Path, e: Error) -> Error {
    match e {
        Error::Io(_) | Error::Hdf5(_) => {
            let reason = if is_no_space(&e) {
                "no space left on device".to_string()
            } else {
                match &e {
                    Error::Io(io) => io.to_string(),
                    Error::Hdf5(s) => s.clone(),
                    _ => unreachable!("matched above"),
                }
            };
            bad(
                flag,
                format!("cannot write {}: {}", path.display(), one_line(&reason)),
            )
        }
        other => other,
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Write `path` through `write(tmp)` into its temporary sibling, then rename it into place; on
/// any failure the temporary file is removed and write failures become [`write_error`]s.
pub fn write_atomic(
    flag: &str,
    path: &Path,
    write: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let tmp = temp_path(path);
    let r = write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(Error::from));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r.map_err(|e| write_error(flag, path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_keep_the_png_extension() {
        assert_eq!(
            temp_path_for(Path::new("a/b.h5"), 7),
            PathBuf::from("a/b.h5.tmp-7")
        );
        assert_eq!(
            temp_path_for(Path::new("p.png"), 7),
            PathBuf::from("./p.png.tmp-7.png")
        );
    }

    #[test]
    fn links_are_the_same_file() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.h5");
        std::fs::write(&a, b"x").unwrap();
        let hard = d.path().join("hard.h5");
        std::fs::hard_link(&a, &hard).unwrap();
        assert!(same_file(&a, &hard));
        #[cfg(unix)]
        {
            let soft = d.path().join("soft.h5");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&soft, &a));
        }
        let dotted = d.path().join(".").join("a.h5");
        assert!(same_file(&dotted, &a));
        assert!(!same_file(&a, &d.path().join("b.h5")));
        // Two paths of a file that does not exist yet.
        assert!(same_file(
            &d.path().join("new.h5"),
            &d.path().join("./new.h5")
        ));
    }

    #[test]
    fn stale_temps_of_dead_processes_go_live_ones_stay() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("o.h5");
        // A pid that cannot exist (above the kernel's pid_max of 2^22).
        let dead = temp_path_for(&out, 4_194_999);
        let live = temp_path_for(&out, std::process::id());
        let other = d.path().join("o.h5.tmp-notapid");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        assert_eq!(remove_stale_temps(&out), vec![dead.clone()]);
        assert!(!dead.exists() && live.exists() && other.exists());
    }

    #[test]
    fn write_errors_name_the_flag_and_no_space() {
        let e = write_error(
            "--out",
            Path::new("x.h5"),
            Error::Io(std::io::Error::from_raw_os_error(28)),
        );
        assert!(e.is_input());
        assert_eq!(
            e.to_string(),
            "--out: cannot write x.h5: no space left on device"
        );
        let e = write_error("--plot", Path::new("p.png"), Error::Numerical("n".into()));
        assert!(!e.is_input());
    }
}
