//! The Slurm scripts of a dataset (`DS/slurm/`): `shards.sbatch`, a job array with one task
//! per shard (`tagrasp batch run DS --shard auto`); `merge.sbatch`, `tagrasp batch merge DS`;
//! and `submit.sh`, which submits the array and then the merge job with
//! `--dependency=afterok:<array>` (it starts once every shard has ended well) and prints both
//! job ids. Logs go to `DS/slurm/logs/`. The paths in the scripts are absolute: the nodes must
//! see the dataset folder and the binary at the same paths (a shared file system).

use super::BatchError;
use std::path::{Path, PathBuf};

/// The job array's resources.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmOptions {
    /// Array tasks (shards).
    pub shards: usize,
    /// CPUs per task (the QD search's threads).
    pub cpus: usize,
    /// The partition (`None`: the cluster's default).
    pub partition: Option<String>,
    /// The time limit per task, in Slurm's notation (`None`: the partition's default).
    pub time: Option<String>,
    /// The prefix of the jobs' names.
    pub job_name: String,
}

/// The three scripts' texts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmScripts {
    /// `shards.sbatch`.
    pub shards: String,
    /// `merge.sbatch`.
    pub merge: String,
    /// `submit.sh`.
    pub submit: String,
}

/// The folder of the scripts inside the dataset folder.
pub const SLURM_DIR: &str = "slurm";

/// `text` quoted for a POSIX shell.
fn shell_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// Refuses what an `#SBATCH` line cannot hold (Slurm splits them at whitespace).
fn sbatch_value(what: &str, value: &str) -> Result<(), BatchError> {
    if value.is_empty()
        || value
            .chars()
            .any(|c| c.is_whitespace() || c == '"' || c == '\'')
    {
        return Err(BatchError::Settings(format!(
            "{what} {value:?}: an #SBATCH line cannot hold an empty value, spaces or quotes"
        )));
    }
    Ok(())
}

/// The scripts that run the dataset at the absolute path `ds` with the binary `exe` (see the
/// module documentation).
pub fn slurm_scripts(
    exe: &Path,
    ds: &Path,
    options: &SlurmOptions,
) -> Result<SlurmScripts, BatchError> {
    if options.shards == 0 {
        return Err(BatchError::Settings("--shards must be at least 1".into()));
    }
    if options.cpus == 0 {
        return Err(BatchError::Settings("--cpus must be at least 1".into()));
    }
    let ds_text = ds.display().to_string();
    let logs = format!("{ds_text}/{SLURM_DIR}/logs");
    sbatch_value("the dataset folder", &ds_text)?;
    sbatch_value("--job-name", &options.job_name)?;
    let mut common = String::new();
    if let Some(partition) = &options.partition {
        sbatch_value("--partition", partition)?;
        common.push_str(&format!("#SBATCH --partition={partition}\n"));
    }
    if let Some(time) = &options.time {
        sbatch_value("--time", time)?;
        common.push_str(&format!("#SBATCH --time={time}\n"));
    }
    let exe = shell_quote(&exe.display().to_string());
    let ds_quoted = shell_quote(&ds_text);
    let shards = format!(
        "#!/bin/bash\n\
         # The shards of {ds_text} as a Slurm job array (written by tagrasp batch slurm).\n\
         #SBATCH --job-name={name}-shards\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         {common}\
         #SBATCH --output={logs}/shard-%A_%a.log\n\
         set -euo pipefail\n\
         exec {exe} batch run {ds_quoted} --shard auto --threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\"\n",
        name = options.job_name,
        last = options.shards - 1,
        cpus = options.cpus,
    );
    let merge = format!(
        "#!/bin/bash\n\
         # The index and summary of {ds_text} (written by tagrasp batch slurm).\n\
         #SBATCH --job-name={name}-merge\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         {common}\
         #SBATCH --output={logs}/merge-%j.log\n\
         set -euo pipefail\n\
         exec {exe} batch merge {ds_quoted}\n",
        name = options.job_name,
    );
    let dir = shell_quote(&format!("{ds_text}/{SLURM_DIR}"));
    let submit = format!(
        "#!/bin/bash\n\
         # Submits the shards of {ds_text} as a job array, then the merge job, which starts once\n\
         # every shard has ended well (afterok). Prints both job ids.\n\
         set -euo pipefail\n\
         dir={dir}\n\
         shards=$(sbatch --parsable \"$dir/shards.sbatch\")\n\
         shards=${{shards%%;*}}\n\
         merge=$(sbatch --parsable --dependency=afterok:\"$shards\" \"$dir/merge.sbatch\")\n\
         merge=${{merge%%;*}}\n\
         echo \"shards $shards, merge $merge\"\n"
    );
    Ok(SlurmScripts {
        shards,
        merge,
        submit,
    })
}

/// Writes the scripts into `DS/slurm/` (atomically; `submit.sh` executable) and makes the logs
/// folder; returns the paths of `shards.sbatch`, `merge.sbatch` and `submit.sh`.
pub fn write_slurm_scripts(ds: &Path, scripts: &SlurmScripts) -> Result<[PathBuf; 3], BatchError> {
    let dir = ds.join(SLURM_DIR);
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(BatchError::io(&logs, "cannot create"))?;
    let paths = [
        dir.join("shards.sbatch"),
        dir.join("merge.sbatch"),
        dir.join("submit.sh"),
    ];
    for (path, text) in paths
        .iter()
        .zip([&scripts.shards, &scripts.merge, &scripts.submit])
    {
        crate::write_atomic(path, text.as_bytes()).map_err(BatchError::io(path, "cannot write"))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
                .map_err(BatchError::io(path, "cannot make executable"))?;
        }
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            shards: 3,
            cpus: 2,
            partition: Some("short".into()),
            time: Some("01:00:00".into()),
            job_name: "tagrasp".into(),
        }
    }

    #[test]
    fn the_array_has_one_task_per_shard_and_the_merge_waits_for_it() {
        let root = std::env::temp_dir();
        let (exe, ds) = (root.join("bin").join("tagrasp"), root.join("ds"));
        let s = slurm_scripts(&exe, &ds, &options()).unwrap();
        let (exe, ds) = (exe.display(), ds.display());
        for line in [
            "#SBATCH --array=0-2".to_owned(),
            "#SBATCH --cpus-per-task=2".to_owned(),
            "#SBATCH --partition=short".to_owned(),
            "#SBATCH --time=01:00:00".to_owned(),
            format!("#SBATCH --output={ds}/slurm/logs/shard-%A_%a.log"),
            format!(
                "exec '{exe}' batch run '{ds}' --shard auto --threads \"${{SLURM_CPUS_PER_TASK:-2}}\""
            ),
        ] {
            assert!(s.shards.lines().any(|l| l == line), "{line}\n{}", s.shards);
        }
        assert!(
            s.merge.contains(&format!("batch merge '{ds}'")),
            "{}",
            s.merge
        );
        assert!(
            s.submit
                .contains("--dependency=afterok:\"$shards\" \"$dir/merge.sbatch\""),
            "{}",
            s.submit
        );
        // #SBATCH lines are read until the first command.
        let first_command = s
            .shards
            .lines()
            .position(|l| l.starts_with("set "))
            .unwrap();
        assert!(
            s.shards
                .lines()
                .skip(first_command)
                .all(|l| !l.starts_with("#SBATCH"))
        );
    }

    #[test]
    fn values_an_sbatch_line_cannot_hold_are_refused() {
        let root = std::env::temp_dir();
        let binary = root.join("t");
        let spaced = root.join("my data").join("ds");
        let e = slurm_scripts(&binary, &spaced, &options())
            .unwrap_err()
            .to_string();
        assert!(e.contains("my data") && e.contains("spaces"), "{e}");
        let none = SlurmOptions {
            shards: 0,
            ..options()
        };
        assert!(slurm_scripts(&binary, &root.join("d"), &none).is_err());
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }
}
