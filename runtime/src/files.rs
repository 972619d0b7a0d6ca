//! Output files of a run directory, which users re-run into.

use std::fs::File;
use std::io;
use std::path::Path;

/// Create `path` as a new file, removing an old regular file there first.
///
/// `File::create` truncates an old file instead, and ext4 (with its default
/// `auto_da_alloc`) then starts writing the new contents back when the file is closed, so
/// the close of a 12 MB recording took milliseconds and the small files written after it
/// waited behind it. Removing the old file avoids that; a viewer that still has it open
/// keeps reading the old run instead of a truncated file. Anything else at `path` (a
/// device such as `/dev/full`, a FIFO, a symbolic link) is opened as `File::create` does:
/// as root, removing it would delete the device node.
pub fn create_replacing(path: &Path) -> io::Result<File> {
    let regular = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file());
    if regular {
        match std::fs::remove_file(path) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    File::create(path)
}

/// [`std::fs::write`] through [`create_replacing`].
pub fn write_replacing(path: &Path, contents: impl AsRef<[u8]>) -> io::Result<()> {
    io::Write::write_all(&mut create_replacing(path)?, contents.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The new contents replace the old, and a reader of the old file keeps what it had.
    #[test]
    fn a_replaced_file_holds_the_new_contents_and_leaves_old_readers_alone() {
        let dir = std::env::temp_dir().join(format!("hil-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("run.json");
        write_replacing(&p, "old run, longer than the new one").unwrap();
        let mut old = File::open(&p).unwrap();
        write_replacing(&p, "new run").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new run");
        let mut was = String::new();
        io::Read::read_to_string(&mut old, &mut was).unwrap();
        assert_eq!(was, "old run, longer than the new one");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A path that is not a regular file is written through, never removed.
    #[test]
    fn a_device_or_a_link_is_written_through_not_removed() {
        let dir = std::env::temp_dir().join(format!("hil-files-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("target.json");
        std::fs::write(&target, "old").unwrap();
        let link = dir.join("link.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_replacing(&link, "new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        std::fs::remove_dir_all(&dir).unwrap();
        // A character device stays one (writing to /dev/null succeeds).
        write_replacing(Path::new("/dev/null"), "x").unwrap();
        assert!(
            !std::fs::metadata("/dev/null")
                .unwrap()
                .file_type()
                .is_file()
        );
    }
}
