//! Atomic file writes: write a temporary file beside the target, then rename it into place, so a
//! reader never sees half a file and a crash never leaves one. Existing files are kept unless the
//! caller says they may be replaced.

use std::io::{Error, ErrorKind, Write};
use std::path::Path;

/// Writes `bytes` to `path` atomically. Fails if `path` exists and `overwrite` is false, and
/// whenever `path` exists and is not a regular file (a device, a directory, a pipe or a symbolic
/// link is never replaced by a file: `--force` onto `/dev/full` used to rename a file over the
/// device node).
///
/// Without `overwrite` the file is put in place by a hard link, which fails if the name was
/// taken in the meantime (a check before a rename would replace a file created between the
/// two); on a file system without hard links, by the rename after the check.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> std::io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        let what = if meta.file_type().is_symlink() {
            Some("a symbolic link")
        } else if meta.is_dir() {
            Some("a directory")
        } else if !meta.is_file() {
            Some("not a regular file (a device, a pipe or a socket)")
        } else {
            None
        };
        if let Some(what) = what {
            return Err(Error::new(
                ErrorKind::AlreadyExists,
                format!("{} is {what}; not replacing it with a file (choose another name)", path.display()),
            ));
        }
        if !overwrite {
            return Err(exists(path));
        }
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::options().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        if overwrite {
            return std::fs::rename(&tmp, path);
        }
        match std::fs::hard_link(&tmp, path) {
            Ok(()) => std::fs::remove_file(&tmp),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => Err(exists(path)),
            // No hard links here (FAT, some network file systems): the check above stands.
            Err(_) => std::fs::rename(&tmp, path),
        }
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The refusal to overwrite `path`.
fn exists(path: &Path) -> Error {
    Error::new(
        ErrorKind::AlreadyExists,
        format!("{} exists; not overwriting it (choose another name, or pass --force)", path.display()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_to_overwrite_unless_asked() {
        let dir = std::env::temp_dir().join(format!("helmsman-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.csv");
        write_atomic(&p, b"one", false).unwrap();
        assert!(write_atomic(&p, b"two", false).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        write_atomic(&p, b"two", true).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A directory, a symbolic link or a device is never replaced by a file, even when asked.
    #[cfg(unix)]
    #[test]
    fn never_replaces_what_is_not_a_regular_file() {
        let dir = std::env::temp_dir().join(format!("helmsman-atomic-special-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let target = dir.join("target.csv");
        std::fs::write(&target, b"kept").unwrap();
        let link = dir.join("link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        for (p, what) in [(dir.join("sub"), "a directory"), (link.clone(), "a symbolic link")] {
            let e = write_atomic(&p, b"new", true).expect_err("refused");
            assert!(e.to_string().contains(what), "{e}");
        }
        let e = write_atomic(Path::new("/dev/null"), b"new", true).expect_err("refused");
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"kept");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
