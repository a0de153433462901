//! Learned terms kept per tool on disk, so a known arthroscope starts converged.
//! One small TOML-like file per tool: `u_n = [x, y, z]`.

use std::path::PathBuf;

/// $STEADY_HOME/tools, or ~/.local/share/steady/tools.
pub fn dir() -> PathBuf {
    if let Some(home) = std::env::var_os("STEADY_HOME") {
        return PathBuf::from(home).join("tools");
    }
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."));
    home.join(".local/share/steady/tools")
}

pub fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "tool name '{name}' is not valid: use letters, digits, '-', '_' and '.'"
        ))
    }
}

pub fn save(name: &str, u_n: [f64; 3]) -> Result<PathBuf, String> {
    check_name(name)?;
    let dir = dir();
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        "# learned gravity force of tool '{name}', N\nu_n = [{:e}, {:e}, {:e}]\n",
        u_n[0], u_n[1], u_n[2]
    );
    std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

pub fn load(name: &str) -> Result<[f64; 3], String> {
    check_name(name)?;
    let path = dir().join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("no saved tool '{name}' ({}: {e})", path.display()))?;
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("u_n"))
        .ok_or(format!("{} has no u_n", path.display()))?;
    let inner = line
        .split_once('[')
        .and_then(|(_, r)| r.split_once(']'))
        .map(|(a, _)| a)
        .ok_or(format!("{}: u_n is not [x, y, z]", path.display()))?;
    let v: Vec<f64> = inner
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{}: u_n is not three numbers", path.display()))?;
    if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
        return Err(format!(
            "{}: u_n is not three finite numbers",
            path.display()
        ));
    }
    Ok([v[0], v[1], v[2]])
}
