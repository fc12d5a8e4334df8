//! Small helpers shared by the subcommands.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// A non-error exit status requested by a command (e.g. a regression bound exceeded).
#[derive(Debug)]
pub struct ExitCode(pub i32);

impl std::fmt::Display for ExitCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "exit status {}", self.0)
    }
}

impl std::error::Error for ExitCode {}

/// Parse `x,y,yaw_deg` (metres, metres, degrees as users type them) into metres and radians.
pub fn parse_pose(s: &str) -> Result<(f32, f32, f32)> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("pose {s:?} must be x,y,yaw_deg (three comma-separated numbers)");
    }
    let mut v = [0f32; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f32>()
            .with_context(|| format!("pose {s:?}: {p:?} is not a number"))?;
        if !v[i].is_finite() {
            bail!("pose {s:?}: {p:?} is not finite");
        }
    }
    // beyond a turn or two the f32 angle has lost its degrees: 1e30 is a typo, not a heading
    if v[2].abs() > 720.0 {
        bail!("pose {s:?}: yaw {} deg is outside [-720, 720]", v[2]);
    }
    Ok((v[0], v[1], v[2].to_radians()))
}

/// Checks a camera angle given in degrees against an open interval, naming the flag (the camera's
/// own check would name its internal radian field).
pub fn check_deg(flag: &str, deg: f32, lo_deg: f32, hi_deg: f32) -> Result<f32> {
    if !(deg.is_finite() && deg > lo_deg && deg < hi_deg) {
        bail!("{flag} {deg} must be in ({lo_deg}, {hi_deg}) degrees");
    }
    Ok(deg)
}

/// Errors unless `(x, y)` lies inside the scene's bounds: outside the house every camera would
/// show nothing but background.
pub fn check_in_bounds(scene: &gvln_scenes::Scene, x: f32, y: f32) -> Result<()> {
    let b = &scene.bounds_m;
    if !b.contains([x, y]) {
        bail!(
            "pose ({x}, {y}) m is outside the scene's bounds (x {} to {}, y {} to {} m): the views would be empty",
            b.min_m[0],
            b.max_m[0],
            b.min_m[1],
            b.max_m[1]
        );
    }
    Ok(())
}

/// Errors unless `path` can be written, checked before a long run rather than after it: opens it
/// for appending (creating the parent directories), which changes nothing in an existing file, and
/// removes it again if it did not exist.
pub fn check_writable(path: &Path) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        ensure_dir(dir)?;
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    if !existed {
        std::fs::remove_file(path).with_context(|| format!("cannot remove {}", path.display()))?;
    }
    Ok(())
}

/// Create `dir` (and parents).
pub fn ensure_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("{} is a file, not a directory", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create directory {}", dir.display()))
}

/// Write bytes to a file with a path-naming error.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degree_flags_are_checked_in_degrees() {
        assert_eq!(check_deg("--pitch-deg", 35.0, -90.0, 90.0).unwrap(), 35.0);
        for bad in [90.0, -90.0, f32::NAN, f32::INFINITY] {
            let e = check_deg("--pitch-deg", bad, -90.0, 90.0).unwrap_err().to_string();
            assert!(e.starts_with("--pitch-deg") && e.contains("(-90, 90) degrees"), "{e}");
        }
        let e = parse_pose("1,2,1e30").unwrap_err().to_string();
        assert!(e.contains("outside [-720, 720]"), "{e}");
        parse_pose("1,2,-720").unwrap();
    }

    #[test]
    fn a_file_where_a_directory_goes_is_named_as_such() {
        let f = std::env::temp_dir().join(format!("gvln-util-file-{}", std::process::id()));
        std::fs::write(&f, b"x").unwrap();
        let e = ensure_dir(&f).unwrap_err().to_string();
        std::fs::remove_file(&f).unwrap();
        assert!(e.contains("is a file, not a directory"), "{e}");
    }

    #[test]
    fn pose_parsing() {
        let (x, y, yaw) = parse_pose("1.5, -2, 90").unwrap();
        assert_eq!((x, y), (1.5, -2.0));
        assert!((yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(parse_pose("1,2").is_err());
        assert!(parse_pose("1,2,abc").unwrap_err().to_string().contains("abc"));
        assert!(parse_pose("1,inf,0").is_err());
    }
}
