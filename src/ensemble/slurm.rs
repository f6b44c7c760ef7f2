//! `ringsph-gpu sweep --emit-slurm FILE`: a Slurm job-array script, one array task per group (case x swept
//! value) and block of seeds; each task is an ordinary ensemble run (`--quiet`) into its own directory
//! `OUT/<group>/block-NNN/`, and `ringsph-gpu merge OUT --out OUT` builds the tables from the pieces.

use std::fmt::Write as _;

use super::Plan;

/// A word for bash: as it is where it is plain, else single-quoted.
pub fn quote(word: &str) -> String {
    if !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "_./=:,+-@%".contains(c)) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// The merge command that follows the job array.
pub fn merge_command(exe: &str, plan: &Plan) -> String {
    let out = quote(&plan.out.display().to_string());
    let by = if plan.by.is_empty() { String::new() } else { format!(" --by {}", plan.by.join(",")) };
    format!("{} merge {out} --out {out}{by}", quote(exe))
}

/// The script and its number of array tasks. `common` are the arguments every task shares (the case
/// unless `--cases`, `--set`s, `--engine`, `--end-time`, `--steps`); `per_task` seeds at most per task;
/// `exe` the binary (the script's `RINGSPH` overrides it); `command` the command line that emitted it.
pub fn script(plan: &Plan, common: &[String], per_task: usize, exe: &str, command: &str) -> (String, usize) {
    let mut tasks: Vec<Vec<String>> = Vec::new();
    for g in &plan.groups {
        let seeds: Vec<u64> = g.runs.iter().map(|(s, _)| *s).collect();
        for (k, block) in seeds.chunks(per_task.max(1)).enumerate() {
            let mut args = common.to_vec();
            if let Some(case) = &g.case {
                args.extend(["--case".to_string(), case.clone()]);
            }
            if let Some(set) = &g.sweep_set {
                args.extend(["--set".to_string(), set.clone()]);
            }
            let out = g.dir.join(format!("block-{k:03}"));
            args.extend(["--seeds".to_string(), super::seeds::format(block), "--out".to_string(), out.display().to_string(), "--quiet".to_string()]);
            tasks.push(args);
        }
    }
    let n = tasks.len();
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "# ringsph-gpu {}: a Slurm job array of {n} tasks ({} groups x blocks of at most {per_task} seeds)", env!("CARGO_PKG_VERSION"), plan.groups.len());
    let _ = writeln!(s, "# written by: {command}");
    let _ = writeln!(s, "# submit: sbatch {{this file}}; when every task is done: {}", merge_command(exe, plan));
    s.push_str("# Add the #SBATCH lines your cluster needs (--partition, --time; --gres=gpu:1 for the gpu engine,\n");
    s.push_str("# --cpus-per-task for the cpu engine). The binary: $RINGSPH, else the path below.\n");
    s.push_str("#SBATCH --job-name=ringsph\n");
    let _ = writeln!(s, "#SBATCH --array=0-{}", n.saturating_sub(1));
    let _ = writeln!(s, "#SBATCH --output={}/slurm-%A_%a.out", plan.out.display());
    s.push_str("set -euo pipefail\n");
    let _ = writeln!(s, "RINGSPH=\"${{RINGSPH:-{}}}\"", exe.replace(['"', '$', '`', '\\'], "_"));
    s.push_str("case \"${SLURM_ARRAY_TASK_ID:?run under sbatch (or set SLURM_ARRAY_TASK_ID)}\" in\n");
    for (i, args) in tasks.iter().enumerate() {
        let words: Vec<String> = args.iter().map(|a| quote(a)).collect();
        let _ = writeln!(s, "  {i}) exec \"$RINGSPH\" {} ;;", words.join(" "));
    }
    s.push_str("  *) echo \"no array task $SLURM_ARRAY_TASK_ID (0-");
    let _ = write!(s, "{}", n.saturating_sub(1));
    s.push_str(")\" >&2; exit 2 ;;\nesac\n");
    (s, n)
}

/// Writes the script of [`script`] to `file` (executable) and creates `plan.out` for the tasks' logs;
/// returns the number of array tasks and the merge command to run after them. The binary named in the
/// script is this one.
pub fn emit(plan: &Plan, common: &[String], per_task: usize, file: &std::path::Path, command: &str) -> Result<(usize, String), super::Error> {
    fn io(p: &std::path::Path) -> impl Fn(std::io::Error) -> super::Error + '_ {
        move |e| super::Error::Io(format!("{}: {e}", p.display()))
    }
    let exe = std::env::current_exe().map_err(io(file))?.display().to_string();
    let (text, n) = script(plan, common, per_task, &exe, command);
    std::fs::create_dir_all(&plan.out).map_err(io(&plan.out))?;
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    let name = file.file_name().and_then(|n| n.to_str()).ok_or_else(|| super::Error::Refused(format!("--emit-slurm {}: not a file name", file.display())))?;
    crate::output::write_atomic(dir, name, text.as_bytes()).map_err(io(file))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(file, std::fs::Permissions::from_mode(0o755)).map_err(io(file))?;
    }
    Ok((n, merge_command(&exe, plan)))
}

#[cfg(test)]
mod tests {
    use super::quote;

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(quote("--case"), "--case");
        assert_eq!(quote("ring.dx=0.5 mm"), "'ring.dx=0.5 mm'");
        assert_eq!(quote("it's"), "'it'\\''s'");
        assert_eq!(quote(""), "''");
    }
}
