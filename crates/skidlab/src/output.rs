//! Safe outputs. Every file a command writes goes to a hidden temporary file beside its final
//! name (`.NAME.XXXXXX.partial`) and is renamed into place when complete, so a reader sees the
//! previous file or a complete new one, never a truncated one; the temporary file is removed on
//! every failure path (and a stale one left by a killed run is removed by the next run).
//!
//! An output path is replaced only if it is a regular file or nothing: a directory, a device,
//! a FIFO or a socket is refused, and so is a symbolic link unless `--follow-symlinks` was
//! given (then the file it points to is replaced and the link kept). An output folder is held
//! with an advisory lock ([`OutputDir`]) so that a second run into it fails at once instead of
//! mixing its files with the first run's.
//!
//! Standard output goes through [`print_out`] (the `outln!` macro): a closed pipe
//! (`skidlab ... | head -1`) or a full device stops the printing but not the command, whose
//! files are still written completely; see [`finish_stdout`].

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use tempfile::NamedTempFile;

use crate::error::Failure;

/// Name of the lock file inside an output folder.
pub const LOCK_FILE: &str = ".skidlab.lock";

static FOLLOW_SYMLINKS: AtomicBool = AtomicBool::new(false);

/// Lets outputs that are symbolic links be written through (`--follow-symlinks`): the file the
/// link points to is replaced and the link kept. Off by default: a link is refused.
pub fn set_follow_symlinks(on: bool) {
    FOLLOW_SYMLINKS.store(on, Ordering::SeqCst);
}

/// True if [`set_follow_symlinks`] turned following on.
pub fn follow_symlinks() -> bool {
    FOLLOW_SYMLINKS.load(Ordering::SeqCst)
}

fn io_err(path: &Path, e: std::io::Error) -> Failure {
    Failure::Runtime(format!("error: cannot write `{}`: {e}", path.display()))
}

fn refuse(flag: &str, path: &Path, why: &str) -> Failure {
    Failure::Input(format!(
        "error: refusing to write `{flag}` `{}`: {why}",
        path.display()
    ))
}

/// Checks that `path` may be replaced by the output of `flag` and returns the path to write:
/// `path` itself when it is a regular file or does not exist, the file a symbolic link points
/// to when following links is on. Anything else is a bad-input [`Failure`] naming the flag,
/// the path and what sits there.
pub fn check_target(flag: &str, path: &Path) -> Result<PathBuf, Failure> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(refuse(flag, &p, &format!("cannot inspect it: {e}"))),
        };
        let ft = meta.file_type();
        if ft.is_file() {
            return Ok(p);
        }
        if !ft.is_symlink() {
            return Err(refuse(
                flag,
                &p,
                &format!(
                    "it is a {}, not a regular file; give the path of a file",
                    skidlab_core::io::kind_of(&ft)
                ),
            ));
        }
        let dest = std::fs::read_link(&p).map_err(|e| refuse(flag, &p, &e.to_string()))?;
        if !follow_symlinks() {
            return Err(refuse(
                flag,
                &p,
                &format!(
                    "it is a symbolic link (to `{}`); pass --follow-symlinks to replace the file it points to, or give another path",
                    dest.display()
                ),
            ));
        }
        p = if dest.is_absolute() {
            dest
        } else {
            p.parent().unwrap_or(Path::new(".")).join(dest)
        };
    }
    Err(refuse(flag, path, "too many levels of symbolic links"))
}

fn parent_of(p: &Path) -> &Path {
    p.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "output".into())
}

/// True for the names of temporary files this module makes (`.NAME.XXXXXX.partial`, with an
/// extension after it for files written by other libraries, and the `.NAME.partial` of older
/// versions).
fn is_partial_name(name: &str) -> bool {
    name.starts_with('.') && name.contains(".partial")
}

/// Removes the temporary files in `dir` left by runs that died (kill -9, power loss): those
/// whose lock can be taken (a live writer holds its temporary file locked). With `only`, just
/// the temporary files of that output name. Temporary folders (of `report`) are removed only
/// when `only` is `None`, which callers use while they hold the folder's [`OutputDir`] lock.
pub fn clean_stale_partials(dir: &Path, only: Option<&str>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if !is_partial_name(&name) {
            continue;
        }
        if let Some(n) = only
            && !name.starts_with(&format!(".{n}."))
        {
            continue;
        }
        let p = e.path();
        let Ok(meta) = std::fs::symlink_metadata(&p) else {
            continue;
        };
        if meta.file_type().is_file() {
            let Ok(f) = File::open(&p) else { continue };
            if f.try_lock().is_ok() {
                let _ = std::fs::remove_file(&p);
            }
        } else if meta.file_type().is_dir() && only.is_none() {
            let _ = std::fs::remove_dir_all(&p);
        }
    }
}

/// A temporary file beside `target`, locked while this process lives (so that
/// [`clean_stale_partials`] leaves it alone) and removed when dropped.
fn temp_beside(target: &Path, ext: Option<&str>) -> Result<NamedTempFile, Failure> {
    let dir = parent_of(target);
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let name = file_name(target);
    clean_stale_partials(dir, Some(&name));
    let suffix = match ext {
        Some(x) => format!(".partial.{x}"),
        None => ".partial".to_string(),
    };
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(&suffix);
    // The file becomes an output: the mode of any file the user creates (0666 less the
    // umask), not tempfile's owner-only 0600.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let tmp = builder
        .tempfile_in(dir)
        .map_err(|e| io_err(&dir.join(format!(".{name}.*{suffix}")), e))?;
    // Marks the file as live; cannot fail on a file nobody else has seen yet.
    let _ = tmp.as_file().try_lock();
    Ok(tmp)
}

fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Renames a synced temporary file over `dest` after checking again that `dest` is a regular
/// file or nothing (it may have changed while the command ran).
fn persist(tmp: NamedTempFile, flag: &str, dest: &Path) -> Result<(), Failure> {
    let now = check_target(flag, dest)?;
    if now != dest {
        return Err(refuse(
            flag,
            dest,
            "it became a symbolic link while the command ran",
        ));
    }
    tmp.persist(dest).map_err(|e| io_err(dest, e.error))?;
    sync_dir(parent_of(dest));
    Ok(())
}

/// A file being written; becomes visible under its final name on [`AtomicFile::commit`], and
/// its temporary file is removed if it is dropped without a commit.
#[derive(Debug)]
pub struct AtomicFile {
    flag: String,
    target: PathBuf,
    dest: PathBuf,
    writer: BufWriter<NamedTempFile>,
}

impl AtomicFile {
    /// Starts writing `target` (its folder is created if missing); see [`check_target`].
    pub fn create(target: &Path) -> Result<Self, Failure> {
        Self::create_for("output", target)
    }

    /// [`AtomicFile::create`] for the output of command-line flag `flag` (named in errors).
    pub fn create_for(flag: &str, target: &Path) -> Result<Self, Failure> {
        let dest = check_target(flag, target)?;
        let tmp = temp_beside(&dest, None)?;
        Ok(Self {
            flag: flag.to_string(),
            target: target.to_path_buf(),
            dest,
            writer: BufWriter::new(tmp),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<NamedTempFile> {
        &mut self.writer
    }

    /// Flushes, syncs and renames into place; returns the path as given to `create`.
    pub fn commit(self) -> Result<PathBuf, Failure> {
        let Self {
            flag,
            target,
            dest,
            writer,
        } = self;
        let tmp = writer
            .into_inner()
            .map_err(|e| io_err(&dest, e.into_error()))?;
        tmp.as_file().sync_all().map_err(|e| io_err(&dest, e))?;
        persist(tmp, &flag, &dest)?;
        Ok(target)
    }
}

/// A temporary path for a file that another library writes by name (plotters' PNGs, rerun's
/// `.rrd`): it ends with the target's extension (plotters picks the format from it), is removed
/// if dropped, and [`PendingPath::commit`] renames it into place.
#[derive(Debug)]
pub struct PendingPath {
    flag: String,
    target: PathBuf,
    dest: PathBuf,
    tmp: NamedTempFile,
}

impl PendingPath {
    /// Reserves a temporary path for `target`, the output of `flag`; see [`check_target`].
    pub fn new_for(flag: &str, target: &Path) -> Result<Self, Failure> {
        let dest = check_target(flag, target)?;
        let ext = dest
            .extension()
            .map(|x| x.to_string_lossy().to_string())
            .filter(|x| !x.is_empty());
        let tmp = temp_beside(&dest, ext.as_deref())?;
        Ok(Self {
            flag: flag.to_string(),
            target: target.to_path_buf(),
            dest,
            tmp,
        })
    }

    /// The temporary path to write.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Syncs the written file and renames it into place; returns the path as given.
    pub fn commit(self) -> Result<PathBuf, Failure> {
        let f = File::open(self.tmp.path()).map_err(|e| io_err(&self.dest, e))?;
        f.sync_all().map_err(|e| io_err(&self.dest, e))?;
        persist(self.tmp, &self.flag, &self.dest)?;
        Ok(self.target)
    }
}

/// A recording error as a failure: a viewer that does not answer, or a signal, is a runtime
/// failure (exit 1); a sink that cannot be opened is bad input (exit 2).
pub fn viz_failure(e: skidlab_viz::VizError) -> Failure {
    use skidlab_viz::VizError as V;
    match e {
        V::NoAnswer { .. } | V::Interrupted { .. } => Failure::Runtime(format!("error: {e}")),
        V::Open { .. } => Failure::Input(format!("error: cannot open the recording: {e}")),
        _ => Failure::Runtime(format!("error: cannot finish the recording: {e}")),
    }
}

/// Flushes a recording and, when it goes to a file (`rrd`, reserved with [`PendingPath`]),
/// checks that the file is complete and renames it into place. Returns the path written, as
/// given; `None` when there is no recording or it is a stream.
pub fn finish_recording(
    rec: Option<skidlab_viz::Recording>,
    rrd: Option<PendingPath>,
) -> Result<Option<PathBuf>, Failure> {
    let Some(r) = rec else { return Ok(None) };
    r.finish().map_err(viz_failure)?;
    // The file sink writes the footer when the last handle is dropped.
    drop(r);
    let Some(p) = rrd else { return Ok(None) };
    if !skidlab_viz::rrd_is_complete(p.path()) {
        return Err(Failure::Runtime(format!(
            "error: cannot write `{}`: the recording is incomplete (a failed write, e.g. a full disk)",
            p.target.display()
        )));
    }
    p.commit().map(Some)
}

/// Runs `produce` on a hidden temporary folder inside `dir` (removed afterwards, whatever
/// happens), then moves each file it returns into `dir` under the same name, each replacing
/// only a regular file or nothing. For libraries that write several files into a folder (the
/// report's figures): no figure is ever visible half written.
pub fn stage_files<E: std::fmt::Display>(
    flag: &str,
    dir: &Path,
    produce: impl FnOnce(&Path) -> Result<Vec<PathBuf>, E>,
) -> Result<Vec<PathBuf>, Failure> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let stage = tempfile::Builder::new()
        .prefix(".stage.")
        .suffix(".partial")
        .tempdir_in(dir)
        .map_err(|e| io_err(dir, e))?;
    let made = produce(stage.path()).map_err(|e| Failure::Runtime(format!("error: {e}")))?;
    let mut out = Vec::new();
    for f in made {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .ok_or_else(|| Failure::Runtime(format!("error: no file name in `{}`", f.display())))?;
        let src = stage.path().join(&name);
        File::open(&src)
            .and_then(|h| h.sync_all())
            .map_err(|e| io_err(&src, e))?;
        let target = dir.join(&name);
        let dest = check_target(flag, &target)?;
        std::fs::rename(&src, &dest).map_err(|e| io_err(&dest, e))?;
        out.push(target);
    }
    sync_dir(dir);
    Ok(out)
}

/// Writes bytes to `target` atomically.
pub fn write_atomic(target: &Path, bytes: &[u8]) -> Result<PathBuf, Failure> {
    write_atomic_for("output", target, bytes)
}

/// [`write_atomic`] for the output of command-line flag `flag`.
pub fn write_atomic_for(flag: &str, target: &Path, bytes: &[u8]) -> Result<PathBuf, Failure> {
    let mut f = AtomicFile::create_for(flag, target)?;
    f.writer().write_all(bytes).map_err(|e| io_err(target, e))?;
    f.commit()
}

/// Writes a value as pretty JSON to `target` atomically.
pub fn write_json<T: serde::Serialize>(target: &Path, value: &T) -> Result<PathBuf, Failure> {
    write_json_for("output", target, value)
}

/// [`write_json`] for the output of command-line flag `flag`.
pub fn write_json_for<T: serde::Serialize>(
    flag: &str,
    target: &Path,
    value: &T,
) -> Result<PathBuf, Failure> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| {
        Failure::Runtime(format!("error: cannot encode `{}`: {e}", target.display()))
    })?;
    write_atomic_for(flag, target, &bytes)
}

/// An output folder held by this process: an advisory lock on `DIR/.skidlab.lock` (which names
/// the holder's pid and command line), released when dropped. Taking it removes the stale
/// temporary files of dead runs from the folder.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    _lock: File,
}

impl OutputDir {
    /// Creates the folder of `flag` if missing and locks it; a folder locked by another run is
    /// a bad-input [`Failure`] naming the folder and the holder, returned at once.
    pub fn acquire(flag: &str, dir: &Path) -> Result<Self, Failure> {
        match std::fs::metadata(dir) {
            Ok(m) if !m.is_dir() => {
                return Err(refuse(
                    flag,
                    dir,
                    &format!(
                        "it is a {}, expected a folder",
                        skidlab_core::io::kind_of(&m.file_type())
                    ),
                ));
            }
            _ => {}
        }
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let lock_path = dir.join(LOCK_FILE);
        if let Ok(m) = std::fs::symlink_metadata(&lock_path)
            && !m.is_file()
        {
            return Err(refuse(
                flag,
                &lock_path,
                &format!(
                    "the lock file is a {}, expected a regular file",
                    skidlab_core::io::kind_of(&m.file_type())
                ),
            ));
        }
        let mut f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(|e| io_err(&lock_path, e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = (&f).take(4096).read_to_string(&mut holder);
                let holder = holder.trim().replace('\n', ", ");
                let holder = if holder.is_empty() {
                    "another process".to_string()
                } else {
                    holder
                };
                return Err(Failure::Input(format!(
                    "error: output folder `{}` (`{flag}`) is in use by another skidlab run ({holder}); wait for it to finish or use another folder",
                    dir.display()
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_err(&lock_path, e)),
        }
        let args: Vec<String> = std::env::args().collect();
        let text = format!("pid {}\ncommand {}\n", std::process::id(), args.join(" "));
        f.set_len(0).map_err(|e| io_err(&lock_path, e))?;
        f.write_all(text.as_bytes())
            .map_err(|e| io_err(&lock_path, e))?;
        clean_stale_partials(dir, None);
        Ok(Self {
            path: dir.to_path_buf(),
            _lock: f,
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A file in the folder.
    pub fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Checks up front, before any work, that each named output of the folder may be replaced
    /// (see [`check_target`]), so that a run is not refused only after it has finished.
    pub fn check_files(&self, flag: &str, names: &[&str]) -> Result<(), Failure> {
        for n in names {
            check_target(flag, &self.join(n))?;
        }
        Ok(())
    }
}

/// The two files of a run's output folder (`skidlab run --out DIR`, `report`,
/// `Testbed::out`): the folder is locked and both targets checked before any work,
/// `timeseries.csv` is written as the runs go, and each file appears only when complete.
#[derive(Debug)]
pub struct RunFiles {
    flag: String,
    dir: OutputDir,
    /// `DIR/timeseries.csv`, being written.
    pub timeseries: AtomicFile,
}

/// What [`RunFiles::finish`] wrote.
#[derive(Debug)]
pub struct RunFilesWritten {
    /// The folder, still locked.
    pub dir: OutputDir,
    /// `DIR/metrics.json`.
    pub metrics: PathBuf,
    /// `DIR/timeseries.csv`.
    pub timeseries: PathBuf,
}

impl RunFiles {
    /// Locks `dir` (created if missing), checks that `metrics.json` may be replaced and starts
    /// `timeseries.csv`; `flag` names the option in errors.
    pub fn open(flag: &str, dir: &Path) -> Result<Self, Failure> {
        let dir = OutputDir::acquire(flag, dir)?;
        dir.check_files(flag, &["metrics.json"])?;
        let timeseries = AtomicFile::create_for(flag, &dir.join("timeseries.csv"))?;
        Ok(Self {
            flag: flag.to_string(),
            dir,
            timeseries,
        })
    }

    /// Commits `timeseries.csv`, then writes `report` as `metrics.json`.
    pub fn finish<T: serde::Serialize>(self, report: &T) -> Result<RunFilesWritten, Failure> {
        let timeseries = self.timeseries.commit()?;
        let metrics = write_json_for(&self.flag, &self.dir.join("metrics.json"), report)?;
        Ok(RunFilesWritten {
            dir: self.dir,
            metrics,
            timeseries,
        })
    }
}

/// The first error met writing standard output, once one has been (later output is dropped).
static STDOUT_ERROR: Mutex<Option<std::io::Error>> = Mutex::new(None);

/// Writes `text` to standard output. After a failed write (a closed pipe, a full device) the
/// error is kept for [`finish_stdout`] and nothing more is printed; the command goes on.
pub fn print_out(text: &str) {
    let Ok(mut err) = STDOUT_ERROR.lock() else {
        return;
    };
    if err.is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()) {
        *err = Some(e);
    }
}

/// Writes `text` to standard error, ignoring failures (there is nowhere left to report them).
pub fn print_err(text: &str) {
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// Prints `warning: MESSAGE` on stderr once per process: a scenario resolved once per case (a
/// sweep, a comparison) says it once.
pub fn warn_once(message: &str) {
    static SAID: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    if let Ok(mut said) = SAID.lock()
        && !said.iter().any(|m| m == message)
    {
        said.push(message.to_owned());
        print_err(&format!("warning: {message}\n"));
    }
}

/// Flushes standard output at the end of a command. A closed pipe (`| head`) is not an error:
/// the reader asked for no more. Any other failure (`>/dev/full`) is returned.
pub fn finish_stdout() -> Result<(), std::io::Error> {
    let mut err = match STDOUT_ERROR.lock() {
        Ok(e) => e,
        Err(p) => p.into_inner(),
    };
    if err.is_none()
        && let Err(e) = std::io::stdout().lock().flush()
    {
        *err = Some(e);
    }
    match err.take() {
        Some(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// `println!` through [`print_out`]: never panics on a closed or full standard output.
#[macro_export]
macro_rules! outln {
    () => { $crate::output::print_out("\n") };
    ($($t:tt)*) => { $crate::output::print_out(&format!("{}\n", format_args!($($t)*))) };
}

/// `print!` through [`print_out`].
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => { $crate::output::print_out(&format!($($t)*)) };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("skidlab-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("dir");
        d
    }

    #[test]
    fn a_dropped_file_leaves_nothing_and_a_committed_one_replaces_the_target() {
        let d = tmp_dir("atomic");
        let t = d.join("x.json");
        std::fs::write(&t, "old").expect("seed");
        {
            let mut f = AtomicFile::create(&t).expect("create");
            f.writer().write_all(b"half").expect("write");
        }
        assert_eq!(std::fs::read_to_string(&t).expect("read"), "old");
        let n = std::fs::read_dir(&d).expect("ls").count();
        assert_eq!(n, 1, "the dropped partial was removed");
        write_atomic(&t, b"new").expect("write");
        assert_eq!(std::fs::read_to_string(&t).expect("read"), "new");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn directories_and_devices_are_refused() {
        let d = tmp_dir("refuse");
        let e = check_target("--json", &d).expect_err("a directory");
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("--json") && e.to_string().contains("directory"));
        let e = check_target("--json", Path::new("/dev/null")).expect_err("a device");
        assert!(e.to_string().contains("character device"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn stale_partials_are_removed_and_live_ones_kept() {
        let d = tmp_dir("stale");
        std::fs::write(d.join(".a.json.abc123.partial"), "stale").expect("seed");
        let live = temp_beside(&d.join("b.json"), None).expect("live");
        clean_stale_partials(&d, None);
        assert!(!d.join(".a.json.abc123.partial").exists());
        assert!(live.path().exists());
        drop(live);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_locked_folder_is_refused_with_the_holder() {
        let d = tmp_dir("lock");
        let held = OutputDir::acquire("--out", &d).expect("first");
        let e = OutputDir::acquire("--out", &d).expect_err("second");
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        drop(held);
        OutputDir::acquire("--out", &d).expect("after release");
        let _ = std::fs::remove_dir_all(&d);
    }
}
