//! Files written all or nothing. Each file is written to a temporary of its own (hidden,
//! named after the final file, this process and a counter: `.lab-test-1.csv.4711.0.tmp`),
//! synced, then renamed into place; a run's files are published together
//! ([`publish`]): under a lock on their directory, so that two runs into one directory
//! publish one after the other, the old files but the first are removed before the
//! first is renamed, so that no kill leaves a new file beside an old one. Temporaries a
//! run leaves are removed when it fails, and by [`remove_pending`], which the CLI calls
//! on SIGINT and SIGTERM; those of dead runs (after SIGKILL) are removed by the next
//! publish into the directory.
//!
//! Every file knuckle writes goes through here, and so through one check of its path
//! ([`check_target`]): a path that does not exist yet, in an existing directory, or a
//! regular file, which is replaced. A device, a FIFO, a socket, a directory or a
//! symbolic link (wherever it points, a loop included) is refused with the reason,
//! before anything is written and again just before the rename. A signal that arrives
//! while a run's files are being renamed into place waits until they all are
//! ([`end_on_signal`]), so that a CSV is never published without its figure.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

/// Held while a run's files are renamed into place: [`end_on_signal`] waits for it.
static PUBLISHING: Mutex<()> = Mutex::new(());

/// Temporaries being written by this process.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes every temporary this process is writing (for a signal handler: a run ended
/// from outside leaves no debris).
pub fn remove_pending() {
    let pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    for p in pending.iter() {
        let _ = std::fs::remove_file(p);
    }
}

/// Ends the process for a signal (SIGINT, SIGTERM, SIGHUP; the CLI's handler): waits
/// for a publish under way to finish, so that a run's files are all in place or none
/// is, removes the temporaries being written, and exits with status 130.
pub fn end_on_signal() -> ! {
    let _publishing = PUBLISHING.lock().unwrap_or_else(|e| e.into_inner());
    remove_pending();
    std::process::exit(130)
}

/// Whether knuckle may write `target`: `Ok` for a path that does not exist in an
/// existing directory, or for a regular file (replaced); an error naming the path and
/// saying what it is otherwise (a device, a FIFO, a socket, a directory, a symbolic
/// link). The one check of every output path (see the module documentation).
pub fn check_target(target: &Path) -> Result<(), WriteError> {
    let refuse = |why: String| WriteError {
        path: target.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, why),
    };
    if target.file_name().is_none() {
        return Err(refuse("not a file name".into()));
    }
    match std::fs::symlink_metadata(target) {
        Ok(m) => {
            use std::os::unix::fs::FileTypeExt;
            let t = m.file_type();
            let what = if t.is_file() {
                return Ok(());
            } else if t.is_symlink() {
                "a symbolic link"
            } else if t.is_dir() {
                "a directory"
            } else if t.is_char_device() {
                "a character device"
            } else if t.is_block_device() {
                "a block device"
            } else if t.is_fifo() {
                "a FIFO"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            };
            Err(refuse(format!("it is {what}; knuckle writes only regular files or new paths")))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            match std::fs::metadata(dir) {
                Ok(m) if m.is_dir() => Ok(()),
                Ok(_) => Err(refuse(format!("{} is not a directory", dir.display()))),
                Err(e) => Err(refuse(format!("its directory {}: {e}", dir.display()))),
            }
        }
        Err(e) => Err(WriteError { path: target.to_path_buf(), source: e }),
    }
}

fn forget(path: &Path) {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    pending.retain(|p| p != path);
}

/// A file being written to its temporary.
pub struct Pending {
    tmp: PathBuf,
    target: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl Pending {
    /// Starts writing `target` (a path in an existing directory that
    /// [`check_target`] accepts).
    pub fn create(target: &Path) -> Result<Pending, WriteError> {
        check_target(target)?;
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = target.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()));
        PENDING.lock().unwrap_or_else(|e| e.into_inner()).push(tmp.clone());
        // A new file, never one that someone placed at the temporary's name: an entry
        // there (a killed run's of the same process id, or a link) is unlinked, never
        // followed, and the file created anew.
        let create = || File::options().write(true).create_new(true).open(&tmp);
        let file = match create() {
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                std::fs::remove_file(&tmp).and_then(|()| create())
            }
            other => other,
        }
        .map_err(|source| {
            forget(&tmp);
            WriteError { path: target.to_path_buf(), source }
        })?;
        Ok(Pending { tmp, target: target.to_path_buf(), writer: Some(BufWriter::new(file)) })
    }

    /// The finished temporary of `target` holding `text`, ready to [`publish`].
    pub fn with_text(target: &Path, text: &str) -> Result<Pending, WriteError> {
        Pending::with_bytes(target, text.as_bytes())
    }

    /// The finished temporary of `target` holding `bytes`, ready to [`publish`].
    pub fn with_bytes(target: &Path, bytes: &[u8]) -> Result<Pending, WriteError> {
        let mut file = Pending::create(target)?;
        file.writer().write_all(bytes).map_err(|e| file.error(e))?;
        file.finish()
    }

    /// The writer of the temporary.
    pub fn writer(&mut self) -> &mut dyn Write {
        self.writer.as_mut().expect("open until finished")
    }

    /// The error of this file for `source`.
    pub fn error(&self, source: std::io::Error) -> WriteError {
        WriteError { path: self.target.clone(), source }
    }

    /// Flushes and syncs the temporary: ready to [`publish`].
    pub fn finish(mut self) -> Result<Pending, WriteError> {
        let writer = self.writer.take().expect("finished once");
        let file = writer.into_inner().map_err(|e| self.error(e.into_error()))?;
        file.sync_all().map_err(|e| self.error(e))?;
        Ok(self)
    }
}

impl Pending {
    /// The finished file as a manifest lists it: its name, size and SHA-256 (read back
    /// from the temporary).
    /// The file is read in blocks, so a long run's CSV is hashed in flat memory.
    pub fn output_file(&self) -> Result<crate::io::manifest::OutputFile, WriteError> {
        use sha2::Digest;
        use std::io::Read;
        let mut file = File::open(&self.tmp).map_err(|e| self.error(e))?;
        let (mut hasher, mut block, mut bytes) = (sha2::Sha256::new(), vec![0u8; 1 << 16], 0u64);
        loop {
            match file.read(&mut block) {
                Ok(0) => break,
                Ok(n) => {
                    hasher.update(&block[..n]);
                    bytes += n as u64;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.error(e)),
            }
        }
        Ok(crate::io::manifest::OutputFile {
            file: self.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            bytes,
            sha256: hasher.finalize().iter().map(|b| format!("{b:02x}")).collect(),
        })
    }
}

/// The temporary's writer, as a [`Write`] of its own (the `csv` crate writes into it).
impl Write for Pending {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer().write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer().flush()
    }
}

impl Drop for Pending {
    /// An unpublished temporary is removed.
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.tmp);
        forget(&self.tmp);
    }
}

/// Publishes finished files of one run together (see the module documentation).
pub fn publish(files: Vec<Pending>) -> Result<(), WriteError> {
    let Some(first) = files.first() else { return Ok(()) };
    let dir = first.target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let lock = File::open(dir).map_err(|e| first.error(e))?;
    lock.lock().map_err(|e| first.error(e))?;
    remove_stale(dir, &files);
    // Checked again under the lock: nothing put in a target's place since it was created.
    for f in &files {
        check_target(&f.target)?;
    }
    let _publishing = PUBLISHING.lock().unwrap_or_else(|e| e.into_inner());
    for f in &files[1..] {
        match std::fs::remove_file(&f.target) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(f.error(e)),
            _ => {}
        }
    }
    for (i, f) in files.iter().enumerate() {
        if i > 0 {
            test_pause();
        }
        std::fs::rename(&f.tmp, &f.target).map_err(|e| f.error(e))?;
        forget(&f.tmp);
    }
    Ok(())
}

/// For the tests only: `KNUCKLE_TEST_PUBLISH_PAUSE_MS` holds a publish this long between
/// two renames, so that a test can send a signal into that window (tests/hardening.rs).
fn test_pause() {
    if let Some(ms) = std::env::var("KNUCKLE_TEST_PUBLISH_PAUSE_MS").ok().and_then(|v| v.parse::<u64>().ok()) {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(10_000)));
    }
}

/// Removes temporaries of these files' names left by processes that no longer run.
fn remove_stale(dir: &Path, files: &[Pending]) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        for f in files {
            let target = f.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let Some(rest) = name.strip_prefix(&format!(".{target}.")).and_then(|r| r.strip_suffix(".tmp")) else {
                continue;
            };
            let pid = rest.split('.').next().and_then(|p| p.parse::<u32>().ok());
            if pid.is_some_and(|p| p != std::process::id() && !Path::new(&format!("/proc/{p}")).exists()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Writes `contents` to `path` through a temporary and publishes it.
pub fn write_atomically(
    path: &Path,
    contents: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let mut file = Pending::create(path)?;
    contents(file.writer()).map_err(|e| file.error(e))?;
    publish(vec![file.finish()?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_entry_at_the_temporarys_name_is_replaced_not_followed() {
        let tmp_dir = tempfile::tempdir().unwrap();
        let dir = tmp_dir.path();
        let target = dir.join("run.csv");
        // What the next temporary of this process will be named: a stale file (a killed
        // run's whose process id came back) and a link to a file elsewhere.
        let elsewhere = dir.join("elsewhere.txt");
        std::fs::write(&elsewhere, "keep").unwrap();
        for stale in [None, Some(&elsewhere)] {
            let n = COUNTER.load(Ordering::Relaxed);
            let tmp = dir.join(format!(".run.csv.{}.{n}.tmp", std::process::id()));
            match stale {
                None => std::fs::write(&tmp, "stale").unwrap(),
                Some(to) => std::os::unix::fs::symlink(to, &tmp).unwrap(),
            }
            write_atomically(&target, |w| w.write_all(b"new")).unwrap();
            assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
            assert!(!tmp.exists(), "the temporary was renamed into place");
        }
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep", "the link was not followed");
    }
}
