//! Checks of the paths given on the command line, before anything is written. What swarm
//! may touch inside its own directories is `swarm_study::disk`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use swarm_study::disk::{refuse_link, same_file};

/// Checks that the file output `path` (given by `flag`) may be written: an existing file is
/// replaced only with `force`, never when it is one of `protected` (the command's inputs and
/// the run files it reads), and never through a symbolic link.
pub fn check_file_output(
    flag: &str,
    path: &Path,
    force: bool,
    protected: &[PathBuf],
) -> Result<()> {
    if let Some(p) = protected.iter().find(|p| same_file(p, path)) {
        bail!(
            "{flag} {} is {}, which swarm reads and never replaces; choose another file",
            path.display(),
            p.display()
        );
    }
    refuse_link(path)?;
    if path.is_dir() {
        bail!("{flag} {} is a directory; give a file name", path.display());
    }
    if path.exists() && !force {
        bail!(
            "{flag} {} already exists; pass --force to replace it, or choose another file",
            path.display()
        );
    }
    Ok(())
}

/// Refuses a path that is not valid UTF-8: run plans and manifests record paths as text,
/// and a path that cannot be recorded would stop a checkpoint halfway through a run.
pub fn utf8_path<'a>(what: &str, path: &'a Path) -> Result<&'a str> {
    path.to_str().with_context(|| {
        format!(
            "{what} {} is not valid UTF-8; swarm records its paths as text, so choose a UTF-8 name",
            path.display()
        )
    })
}
