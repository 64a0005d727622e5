//! The iceoryx2 config and log level of a run.

use super::*;

/// The iceoryx2 log level of the project's processes: [`LOG_LEVEL_ENV`] (`IOX2_LOG_LEVEL`:
/// trace, debug, info, warn, error or fatal, any case) if set to one of those, else
/// [`LogLevel::Error`].
///
/// Why not iceoryx2's default (info): iceoryx2 logs expected events of a crashed peer as
/// warnings (e.g. "Detected dead node ... Trying to cleanup stale resources" when a killed
/// guidance's ports are found), with the `Debug` form of the object concerned as the origin
/// (5-6 KB of service config per line), and "No config file was loaded" when a dead node's
/// cleanup falls back to iceoryx2's global config. The project reports every failure itself
/// through [`ServiceError`]; iceoryx2's errors ("this should never happen", corrupted
/// system) are still shown.
pub fn project_log_level() -> LogLevel {
    static LEVEL: std::sync::OnceLock<LogLevel> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        match std::env::var(LOG_LEVEL_ENV)
            .unwrap_or_default()
            .to_ascii_lowercase()
            .as_str()
        {
            "trace" => LogLevel::Trace,
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" => LogLevel::Warn,
            "fatal" => LogLevel::Fatal,
            // Unset, "error", or a value iceoryx2 would not know either.
            _ => LogLevel::Error,
        }
    })
}

/// Sets iceoryx2's log level to [`project_log_level`], once per process. Called by
/// [`run_config`], through which every node, node list and cleanup of the project goes, so
/// every process gets it before iceoryx2 can log anything.
pub fn quiet_iceoryx2_log() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level(project_log_level()));
}

/// The iceoryx2 config of a run: [`Config::default()`] with the root [`iceoryx2_root`] and
/// the global prefix [`RunId::prefix`]. Also sets iceoryx2's log level
/// ([`quiet_iceoryx2_log`]).
pub fn run_config(run: &RunId) -> Config {
    quiet_iceoryx2_log();
    let mut config = Config::default();
    // A root iceoryx2 refuses keeps iceoryx2's default here; `make_node` refuses to start
    // with it (`check_root_setting`), so no run ever uses the fallback.
    if let Some(root) = iceoryx2_root()
        .to_str()
        .and_then(|r| Path::new(r.as_bytes()).ok())
    {
        config.global.set_root_path(&root);
    }
    // A validated run id gives a prefix of at most 38 bytes of [a-z0-9_-]: always a valid
    // file name.
    config.global.prefix = FileName::new(run.prefix().as_bytes())
        .expect("a validated run id always yields a valid iceoryx2 prefix");
    config
}
