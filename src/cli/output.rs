//! Where the CLI writes its files (`-o`, `--svg`, charts): never over one of the command's own
//! inputs, never two outputs to one file, never over a file that exists unless `--force`; and
//! each is written to a temporary file beside it and renamed into place, so a write that fails
//! half-way (a full disk, a kill) leaves the old file whole and no half-written one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// What names a file: its device and inode if it exists (hard links and `./x` alike), else its
/// canonical directory and its name.
#[derive(PartialEq, Eq)]
enum Identity {
    Existing(u64, u64),
    New(PathBuf),
}

fn identity(path: &Path) -> Identity {
    if let Ok(meta) = std::fs::metadata(path) {
        return Identity::Existing(meta.dev(), meta.ino());
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let dir = parent.canonicalize().unwrap_or_else(|_| parent.to_path_buf());
    Identity::New(dir.join(path.file_name().unwrap_or_default()))
}

/// Checks a command's outputs against its inputs and each other before anything is written.
pub(super) fn check(inputs: &[&Path], outputs: &[&Path], force: bool) -> Result<()> {
    for (i, output) in outputs.iter().enumerate() {
        let id = identity(output);
        if let Some(input) = inputs.iter().find(|input| identity(input) == id) {
            bail!(
                "{} is this command's input {}: writing it would destroy what is read (hint: write to another file; --force does not allow this)",
                output.display(),
                input.display()
            );
        }
        if let Some(other) = outputs[..i].iter().find(|other| identity(other) == id) {
            bail!(
                "{} and {} are one file given as two outputs (hint: give each output its own file)",
                other.display(),
                output.display()
            );
        }
        if !force && std::fs::symlink_metadata(output).is_ok() {
            bail!("{} exists (hint: --force replaces it, or choose another name)", output.display());
        }
        if std::fs::metadata(output).is_ok_and(|m| m.is_dir()) {
            bail!("{} is a directory (hint: name a file inside it)", output.display());
        }
    }
    Ok(())
}

/// A file being written: a temporary file beside its target until [`PendingFile::commit`]
/// renames it into place; dropped uncommitted, it is removed.
pub(super) struct PendingFile {
    target: PathBuf,
    temporary: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl PendingFile {
    /// Starts writing `target`.
    pub(super) fn create(target: &Path) -> Result<PendingFile> {
        let name = target.file_name().with_context(|| format!("{} names no file", target.display()))?;
        let temporary = target.with_file_name(format!(
            ".{}.hilbridge-{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file =
            File::create(&temporary).with_context(|| format!("cannot create {}", temporary.display()))?;
        Ok(PendingFile { target: target.to_path_buf(), temporary, writer: Some(BufWriter::new(file)) })
    }

    /// Where its bytes go.
    pub(super) fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("only taken by commit")
    }

    /// Flushes, syncs and renames it over its target.
    pub(super) fn commit(mut self) -> Result<()> {
        let target = self.target.display().to_string();
        let mut writer = self.writer.take().expect("committed once");
        writer.flush().with_context(|| format!("cannot write {target}"))?;
        let file = writer
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {target}"))?;
        file.sync_all().with_context(|| format!("cannot write {target}"))?;
        std::fs::rename(&self.temporary, &self.target).with_context(|| format!("cannot write {target}"))
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Writes `bytes` to `target` through a [`PendingFile`].
pub(super) fn write_file(target: &Path, bytes: &[u8]) -> Result<()> {
    let mut file = PendingFile::create(target)?;
    file.writer().write_all(bytes).with_context(|| format!("cannot write {}", target.display()))?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hilbridge-output-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn an_output_that_is_an_input_by_any_name_is_refused_even_with_force() {
        let dir = scratch("input");
        let input = dir.join("a.dbc");
        std::fs::write(&input, "x").unwrap();
        let same = dir.join(".").join("a.dbc");
        let error = check(&[&input], &[&same], true).unwrap_err().to_string();
        assert!(error.contains("is this command's input"), "{error}");
        let link = dir.join("b.dbc");
        std::fs::hard_link(&input, &link).unwrap();
        assert!(check(&[&input], &[&link], true).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn two_outputs_to_one_new_file_an_existing_file_and_a_directory_are_refused() {
        let dir = scratch("outputs");
        let csv = dir.join("a.csv");
        let error = check(&[], &[&csv, &dir.join("./a.csv")], false).unwrap_err().to_string();
        assert!(error.contains("one file given as two outputs"), "{error}");
        std::fs::write(&csv, "old").unwrap();
        let error = check(&[], &[&csv], false).unwrap_err().to_string();
        assert!(error.ends_with("exists (hint: --force replaces it, or choose another name)"), "{error}");
        check(&[], &[&csv], true).unwrap();
        assert!(check(&[], &[&dir], true).unwrap_err().to_string().contains("is a directory"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_is_replaced_whole_or_not_at_all() {
        let dir = scratch("pending");
        let target = dir.join("chart.svg");
        std::fs::write(&target, "old").unwrap();
        {
            let mut pending = PendingFile::create(&target).unwrap();
            pending.writer().write_all(b"half").unwrap();
        }
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left");
        write_file(&target, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
