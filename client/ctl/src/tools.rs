//! Learned terms kept per tool on disk, so a known arthroscope starts converged.
//! One small TOML-like file per tool: `u_n = [x, y, z]`.

use std::path::PathBuf;
use steady_cli::FileError;

/// Why a tool's learned term could not be saved or loaded.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    #[error("tool name '{0}' is not valid: use letters, digits, '-', '_' and '.'")]
    Name(String),
    #[error(transparent)]
    File(#[from] FileError),
    #[error("no saved tool '{name}' ({}: {source})", path.display())]
    NotSaved {
        name: String,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} has no u_n", .0.display())]
    NoLearnedForce(PathBuf),
    /// `u_n` is there, but not `[x, y, z]` of three finite numbers.
    #[error("{}: u_n is {reason}", path.display())]
    BadLearnedForce { path: PathBuf, reason: &'static str },
}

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

pub fn check_name(name: &str) -> Result<(), ToolError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(ToolError::Name(name.to_string()))
    }
}

pub fn save(name: &str, u_n: [f64; 3]) -> Result<PathBuf, ToolError> {
    check_name(name)?;
    let dir = dir();
    std::fs::create_dir_all(&dir).map_err(|e| FileError::new("create", &dir, e))?;
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        "# learned gravity force of tool '{name}', N\nu_n = [{:e}, {:e}, {:e}]\n",
        u_n[0], u_n[1], u_n[2]
    );
    std::fs::write(&path, text).map_err(|e| FileError::new("write", &path, e))?;
    Ok(path)
}

pub fn load(name: &str) -> Result<[f64; 3], ToolError> {
    check_name(name)?;
    let path = dir().join(format!("{name}.toml"));
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(source) => {
            return Err(ToolError::NotSaved {
                name: name.to_string(),
                path,
                source,
            });
        }
    };
    let bad = |reason| ToolError::BadLearnedForce {
        path: path.clone(),
        reason,
    };
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("u_n"))
        .ok_or_else(|| ToolError::NoLearnedForce(path.clone()))?;
    let inner = line
        .split_once('[')
        .and_then(|(_, r)| r.split_once(']'))
        .map(|(a, _)| a)
        .ok_or_else(|| bad("not [x, y, z]"))?;
    let v: Vec<f64> = inner
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad("not three numbers"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|x| x.is_finite()) => Ok([x, y, z]),
        _ => Err(bad("not three finite numbers")),
    }
}
