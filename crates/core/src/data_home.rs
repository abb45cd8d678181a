//! regseg's per-user data folder (secret keys, caches, the yeses to TorchScript modules):
//! where it is, from the environment.

use std::path::PathBuf;

/// Why there is no data home: the variable that named it (or none) and its value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "no data home for regseg's secret keys and caches: {why}; set REGSEG_HOME (or \
     XDG_DATA_HOME, or HOME) to an absolute folder (nothing was written)"
)]
pub struct DataHomeError {
    pub why: String,
}

/// regseg's per-user data folder: `$REGSEG_HOME`, `$XDG_DATA_HOME/regseg`, or
/// `~/.local/share/regseg`. It holds secret keys, so an empty or relative value (which
/// would put them in whatever folder regseg runs from) is an error, never `.`.
pub fn data_home() -> Result<PathBuf, DataHomeError> {
    data_home_from(|name| std::env::var_os(name))
}

/// [`data_home`] over the variables `var` gives.
fn data_home_from(
    var: impl Fn(&str) -> Option<std::ffi::OsString>,
) -> Result<PathBuf, DataHomeError> {
    let absolute = |name: &str, value: std::ffi::OsString| {
        let dir = PathBuf::from(&value);
        if value.is_empty() {
            Err(DataHomeError {
                why: format!("{name} is set but empty"),
            })
        } else if !dir.is_absolute() {
            Err(DataHomeError {
                why: format!(
                    "{name} is the relative path {:?}",
                    dir.display().to_string()
                ),
            })
        } else {
            Ok(dir)
        }
    };
    if let Some(dir) = var("REGSEG_HOME") {
        return absolute("REGSEG_HOME", dir);
    }
    if let Some(dir) = var("XDG_DATA_HOME") {
        return Ok(absolute("XDG_DATA_HOME", dir)?.join("regseg"));
    }
    match var("HOME") {
        Some(home) => Ok(absolute("HOME", home)?.join(".local/share/regseg")),
        None => Err(DataHomeError {
            why: "none of REGSEG_HOME, XDG_DATA_HOME and HOME is set".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_or_relative_data_home_is_an_error_naming_what_to_set() {
        let with = |vars: &[(&str, &str)]| {
            let vars: Vec<(String, String)> = vars
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            data_home_from(move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.into()))
        };
        for vars in [
            &[("REGSEG_HOME", ""), ("HOME", "/home/u")][..],
            &[("REGSEG_HOME", "rel/dir")],
            &[("XDG_DATA_HOME", ""), ("HOME", "/home/u")],
            &[("XDG_DATA_HOME", "share")],
            &[("HOME", "")],
            &[("HOME", ".")],
            &[],
        ] {
            let err = with(vars).unwrap_err().to_string();
            assert!(
                err.contains("set REGSEG_HOME") && err.contains("absolute"),
                "{vars:?}: {err}"
            );
        }
        assert_eq!(
            with(&[("REGSEG_HOME", "/d"), ("HOME", "")]).unwrap(),
            PathBuf::from("/d")
        );
        assert_eq!(
            with(&[("XDG_DATA_HOME", "/x")]).unwrap(),
            PathBuf::from("/x/regseg")
        );
        assert_eq!(
            with(&[("HOME", "/home/u")]).unwrap(),
            PathBuf::from("/home/u/.local/share/regseg")
        );
    }
}
