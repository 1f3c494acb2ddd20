//! How the methods of an evaluation are tuned: the route follower, the turn in place, the scan
//! memory, the stuck recovery, the safety filter for moving crowds and the low level's fixed
//! weights, read from an evaluation
//! config file (`nav-eval --config eval.toml`) and from the flags that override it, and
//! checked against the methods chosen: a setting that no chosen method uses is an error.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bench::recovery::StuckRecovery;
use bench::shield::ShieldConfig;
use bench::walker_motion::WalkerModel;
use hrl::weights::SkillWeights;
use nav_plan::explored::ExplorerConfig;
use nav_sim::config::EnvConfig;
use serde::Deserialize;

use crate::methods::{Driver, Guide, Method, MethodOptions, RECOVERY_HOLD_STEPS, TurnInPlace};

/// The evaluation config file: every table optional, unknown keys rejected.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfigFile {
    /// `[route]`: how the methods with a guide follow their routes.
    pub route: Option<RouteTable>,
    /// `[turn_in_place]`: the learned methods with a guide turning toward a route point far
    /// off their heading.
    pub turn_in_place: Option<TurnTable>,
    /// `[memory]`: the scan memory of the `*-memory` methods and its planner
    /// ([`ExplorerConfig`]'s fields).
    pub memory: Option<ExplorerConfig>,
    /// `[recovery]`: the learned methods recovering once their robot is stuck.
    pub recovery: Option<RecoveryTable>,
    /// `[low_level]`: the fixed skill weights of the `low-level*` methods.
    pub low_level: Option<LowLevelTable>,
    /// `[shield]`: the learned methods' commands checked against where the movers of the
    /// scan are going ([`ShieldConfig`]'s fields, and `enabled`).
    pub shield: Option<ShieldTable>,
}

/// `[shield]` of the evaluation config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldTable {
    /// `false`: no filter.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// A model file of the learned walker prediction (`bench::walker_motion`), relative to
    /// the config file: the tracks' walks are predicted with it instead of at constant
    /// velocity.
    #[serde(default)]
    pub walker_model: Option<PathBuf>,
    /// Its settings.
    #[serde(flatten)]
    pub settings: ShieldConfig,
}

/// `[route]` of the evaluation config.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteTable {
    /// Metres ahead on the route to steer for (every driver's default otherwise: DWA 1.5,
    /// the learned ones 2).
    pub lookahead_m: f32,
}

/// `[turn_in_place]` of the evaluation config.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnTable {
    /// `false`: never turn in place.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// The angles.
    #[serde(flatten)]
    pub angles: TurnInPlace,
}

/// `[recovery]` of the evaluation config.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoveryTable {
    /// Steps of commanded motion with the pose unchanged before the recovery starts.
    pub stuck_steps: u32,
    /// Steps an escape that moved the robot is held.
    #[serde(default = "recovery_hold")]
    pub hold_steps: u32,
}

/// `[low_level]` of the evaluation config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LowLevelTable {
    /// The five skill weights (collision, progress, speed, smoothness, safety), each in
    /// [0, 0.2].
    pub weights: Vec<f32>,
}

fn yes() -> bool {
    true
}

fn recovery_hold() -> u32 {
    RECOVERY_HOLD_STEPS
}

/// The flags that override the evaluation config (`None`: not given).
#[derive(Debug, Clone, Default)]
pub struct TuningFlags {
    /// `--route-lookahead`.
    pub route_lookahead: Option<f32>,
    /// `--turn-in-place`: `Some(None)` is `off`.
    pub turn_in_place: Option<Option<f32>>,
    /// `--low-level-weights`.
    pub low_level_weights: Option<SkillWeights>,
    /// `--stuck-recovery`.
    pub stuck_recovery: Option<u32>,
}

/// A group of settings, and the methods that use it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Setting {
    /// The route follower's lookahead.
    Route,
    /// The rotation shim.
    TurnInPlace,
    /// The scan memory.
    Memory,
    /// The stuck recovery.
    Recovery,
    /// The low level's fixed weights.
    LowLevel,
    /// The safety filter for moving crowds.
    Shield,
}

impl Setting {
    /// Whether `method` uses the setting.
    fn used_by(self, method: Method) -> bool {
        let learned = method.driver.is_learned();
        match self {
            Setting::Route => method.guide.follows_routes(),
            Setting::TurnInPlace => learned && method.guide.follows_routes(),
            Setting::Memory => method.guide == Guide::Memory,
            Setting::Recovery | Setting::Shield => learned,
            Setting::LowLevel => method.driver == Driver::LowLevel,
        }
    }

    /// The methods that use it, in words.
    fn users(self) -> &'static str {
        match self {
            Setting::Route => "the methods with a route or scan-memory guide (*-route, *-memory)",
            Setting::TurnInPlace => {
                "the learned methods with a route or scan-memory guide (e.g. ec-hrl-route, low-level-memory)"
            }
            Setting::Memory => "the scan-memory methods (*-memory)",
            Setting::Recovery | Setting::Shield => {
                "the learned methods (every method but dwa and dwa-route)"
            }
            Setting::LowLevel => {
                "the low level alone (low-level, low-level-route, low-level-memory)"
            }
        }
    }
}

/// Why the tuning cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TuningError {
    /// The config file cannot be read.
    #[error("evaluation config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The config file is not valid (TOML syntax, an unknown key, a wrong type; toml names
    /// the line and column).
    #[error("evaluation config {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong, and where.
        message: String,
    },
    /// A value is out of its bounds.
    #[error("{origin}: {problem}")]
    Value {
        /// The flag, or the file and the key.
        origin: String,
        /// What is wrong.
        problem: String,
    },
    /// A setting is given that no chosen method uses.
    #[error("{origin} is used only by {users}; none of the chosen methods ({chosen}) is one")]
    Unused {
        /// The flag or the table, with its file.
        origin: String,
        /// The methods that would use it.
        users: &'static str,
        /// The methods chosen.
        chosen: String,
    },
}

/// Method options, with where each group of settings was given.
#[derive(Debug, Clone, Default)]
pub struct Tuning {
    /// The options the methods are set up with.
    pub options: MethodOptions,
    /// The settings given by the user, with their origin (a flag, or a table of a file).
    given: Vec<(Setting, String)>,
}

impl Tuning {
    /// The tuning of the config file at `file` (if given), overridden by `flags`, with every
    /// value checked.
    pub fn resolve(file: Option<&Path>, flags: &TuningFlags) -> Result<Self, TuningError> {
        let mut tuning = Tuning::default();
        if let Some(path) = file {
            let shown = path.display().to_string();
            let text = std::fs::read_to_string(path).map_err(|source| TuningError::Read {
                path: shown.clone(),
                source,
            })?;
            let parsed: EvalConfigFile = toml::from_str(&text).map_err(|e| TuningError::Parse {
                path: shown.clone(),
                message: e.to_string().trim_end().to_string(),
            })?;
            tuning.apply_file(&parsed, &shown, path.parent().unwrap_or(Path::new("")))?;
        }
        tuning.apply_flags(flags)?;
        Ok(tuning)
    }

    fn apply_file(
        &mut self,
        file: &EvalConfigFile,
        path: &str,
        folder: &Path,
    ) -> Result<(), TuningError> {
        let origin = |table: &str| format!("[{table}] in {path}");
        let value = |key: &str, problem: String| TuningError::Value {
            origin: format!("{path}: `{key}`"),
            problem,
        };
        if let Some(route) = file.route {
            check_lookahead(route.lookahead_m).map_err(|p| value("route.lookahead_m", p))?;
            self.options.lookahead_m = Some(route.lookahead_m);
            self.given.push((Setting::Route, origin("route")));
        }
        if let Some(turn) = file.turn_in_place {
            check_turn(turn.angles).map_err(|p| value("turn_in_place", p))?;
            self.options.turn_in_place = turn.enabled.then_some(turn.angles);
            self.given
                .push((Setting::TurnInPlace, origin("turn_in_place")));
        }
        if let Some(memory) = file.memory {
            memory
                .validate()
                .map_err(|e| value("memory", e.to_string()))?;
            self.options.memory = memory;
            self.given.push((Setting::Memory, origin("memory")));
        }
        if let Some(recovery) = file.recovery {
            self.options.recovery = Some(
                StuckRecovery::for_robot(
                    &EnvConfig::default(),
                    recovery.stuck_steps,
                    recovery.hold_steps,
                )
                .map_err(|e| value("recovery", e.to_string()))?,
            );
            self.given.push((Setting::Recovery, origin("recovery")));
        }
        if let Some(low) = &file.low_level {
            self.options.low_level_weights =
                SkillWeights::checked(&low.weights).map_err(|p| value("low_level.weights", p))?;
            self.given.push((Setting::LowLevel, origin("low_level")));
        }
        if let Some(shield) = &file.shield {
            shield
                .settings
                .validate()
                .map_err(|e| value("shield", e.to_string()))?;
            self.options.shield = shield.enabled.then_some(shield.settings);
            self.options.walker_model = match &shield.walker_model {
                Some(model) if shield.enabled => Some(Arc::new(
                    WalkerModel::load(&folder.join(model))
                        .map_err(|e| value("shield.walker_model", e.to_string()))?,
                )),
                _ => None,
            };
            self.given.push((Setting::Shield, origin("shield")));
        }
        Ok(())
    }

    fn apply_flags(&mut self, flags: &TuningFlags) -> Result<(), TuningError> {
        let value = |flag: &str, problem: String| TuningError::Value {
            origin: flag.to_string(),
            problem,
        };
        if let Some(m) = flags.route_lookahead {
            check_lookahead(m).map_err(|p| value("--route-lookahead", p))?;
            self.options.lookahead_m = Some(m);
            self.given
                .push((Setting::Route, "--route-lookahead".into()));
        }
        if let Some(turn) = flags.turn_in_place {
            self.options.turn_in_place = match turn {
                None => None,
                Some(above_deg) => {
                    let angles = TurnInPlace {
                        above_deg,
                        ..self.options.turn_in_place.unwrap_or_default()
                    };
                    check_turn(angles).map_err(|p| value("--turn-in-place", p))?;
                    Some(angles)
                }
            };
            self.given
                .push((Setting::TurnInPlace, "--turn-in-place".into()));
        }
        if let Some(weights) = flags.low_level_weights {
            self.options.low_level_weights = weights;
            self.given
                .push((Setting::LowLevel, "--low-level-weights".into()));
        }
        if let Some(steps) = flags.stuck_recovery {
            let hold = self
                .options
                .recovery
                .map_or(RECOVERY_HOLD_STEPS, |r| r.hold_steps);
            self.options.recovery = Some(
                StuckRecovery::for_robot(&EnvConfig::default(), steps, hold)
                    .map_err(|e| value("--stuck-recovery", e.to_string()))?,
            );
            self.given
                .push((Setting::Recovery, "--stuck-recovery".into()));
        }
        Ok(())
    }

    /// Fails when a setting was given that none of `methods` uses.
    pub fn check_used_by(&self, methods: &[Method]) -> Result<(), TuningError> {
        for (setting, origin) in &self.given {
            if !methods.iter().any(|&m| setting.used_by(m)) {
                let chosen: Vec<&str> = methods.iter().map(|m| m.name()).collect();
                return Err(TuningError::Unused {
                    origin: origin.clone(),
                    users: setting.users(),
                    chosen: chosen.join(", "),
                });
            }
        }
        Ok(())
    }
}

/// A route lookahead must be a finite number of metres above 0 (and at most 50).
fn check_lookahead(m: f32) -> Result<(), String> {
    if m.is_finite() && m > 0.0 && m <= MAX_LOOKAHEAD_M {
        Ok(())
    } else {
        Err(format!(
            "{m} is not a lookahead: it must be above 0 and at most {MAX_LOOKAHEAD_M} metres"
        ))
    }
}

/// The longest route lookahead accepted (m): beyond, the route point is as good as the goal.
pub const MAX_LOOKAHEAD_M: f32 = 50.0;

/// The angles of a turn in place must satisfy `0 <= below < above <= 180`.
fn check_turn(turn: TurnInPlace) -> Result<(), String> {
    let TurnInPlace {
        above_deg,
        below_deg,
    } = turn;
    if (0.0..above_deg).contains(&below_deg) && above_deg <= 180.0 {
        Ok(())
    } else {
        Err(format!(
            "turning in place above {above_deg} and until below {below_deg} degrees: they must \
             satisfy 0 <= below < above <= 180"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::TURN_BELOW_DEG;
    use clap::ValueEnum;

    fn method(name: &str) -> Method {
        Method::from_str(name, false).unwrap()
    }

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let path =
            std::env::temp_dir().join(format!("eval-config-{}-{name}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn the_file_sets_every_group_and_the_flags_override_it() {
        let path = write(
            "full",
            "[route]\nlookahead_m = 3.0\n[turn_in_place]\nabove_deg = 60.0\n\
             [memory]\nmargin_m = 20.0\nreplan_every = 5\n[recovery]\nstuck_steps = 4\n\
             [low_level]\nweights = [0.0, 0.2, 0.1, 0.1, 0.05]\n[shield]\nhorizon_s = 2.5\n",
        );
        let tuning = Tuning::resolve(Some(&path), &TuningFlags::default()).unwrap();
        let o = tuning.options;
        assert_eq!(o.lookahead_m, Some(3.0));
        assert_eq!(o.turn_in_place.unwrap().above_deg, 60.0);
        assert_eq!(o.turn_in_place.unwrap().below_deg, TURN_BELOW_DEG);
        assert_eq!((o.memory.margin_m, o.memory.replan_every), (20.0, 5));
        assert_eq!(o.memory.detour_m, ExplorerConfig::default().detour_m);
        assert_eq!(o.recovery.unwrap().after_steps, 4);
        assert_eq!(o.low_level_weights.0, [0.0, 0.2, 0.1, 0.1, 0.05]);
        let shield = o.shield.unwrap();
        assert_eq!(shield.horizon_s, 2.5);
        assert_eq!(shield.margin_m, ShieldConfig::default().margin_m);
        let flags = TuningFlags {
            turn_in_place: Some(None),
            route_lookahead: Some(1.0),
            ..TuningFlags::default()
        };
        let tuning = Tuning::resolve(Some(&path), &flags).unwrap();
        assert_eq!(tuning.options.turn_in_place, None);
        assert_eq!(tuning.options.lookahead_m, Some(1.0));
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn bad_files_are_errors_naming_the_file_the_key_and_the_line() {
        let cases = [
            ("unknown-table", "[router]\nlookahead_m = 2.0\n", "router"),
            ("unknown-key", "[memory]\nmargin = 2.0\n", "margin"),
            ("line", "\n\n[route]\nlookahead_m = \"far\"\n", "line 4"),
            (
                "lookahead",
                "[route]\nlookahead_m = -1.0\n",
                "route.lookahead_m",
            ),
            (
                "turn",
                "[turn_in_place]\nabove_deg = 10.0\n",
                "turn_in_place",
            ),
            ("memory", "[memory]\nreplan_every = 0\n", "replan_every"),
            ("recovery", "[recovery]\nstuck_steps = 0\n", "recovery"),
            ("shield", "[shield]\nhorizon_s = 0.0\n", "horizon_s"),
            ("shield-key", "[shield]\nhorizon = 2.0\n", "horizon"),
            (
                "shield-movers",
                "[shield]\nmovers = \"psychic\"\n",
                "true-future",
            ),
            (
                "weights",
                "[low_level]\nweights = [0.1, 0.1]\n",
                "5 weights",
            ),
            (
                "weights6",
                "[low_level]\nweights = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\n",
                "6 given",
            ),
            (
                "weight",
                "[low_level]\nweights = [0.1, 0.1, 0.1, 0.1, 0.3]\n",
                "0.3",
            ),
        ];
        for (name, text, part) in cases {
            let path = write(name, text);
            let err = Tuning::resolve(Some(&path), &TuningFlags::default())
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&path.display().to_string()) && err.contains(part),
                "{name}: {err}"
            );
            std::fs::remove_file(path).unwrap();
        }
        let missing = Path::new("no-such-eval-config.toml");
        let err = Tuning::resolve(Some(missing), &TuningFlags::default()).unwrap_err();
        assert!(
            err.to_string().contains("no-such-eval-config.toml"),
            "{err}"
        );
    }

    #[test]
    fn a_setting_no_chosen_method_uses_is_an_error_that_names_its_users() {
        let flags = TuningFlags {
            turn_in_place: Some(Some(30.0)),
            ..TuningFlags::default()
        };
        let tuning = Tuning::resolve(None, &flags).unwrap();
        let err = tuning
            .check_used_by(&[method("ec-hrl"), method("dwa-route")])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--turn-in-place")
                && err.contains("ec-hrl-route")
                && err.contains("dwa-route"),
            "{err}"
        );
        assert!(tuning.check_used_by(&[method("hrl-memory")]).is_ok());
        let path = write("memory-unused", "[memory]\nmargin_m = 10.0\n");
        let tuning = Tuning::resolve(Some(&path), &TuningFlags::default()).unwrap();
        let err = tuning
            .check_used_by(&[method("ec-hrl-route")])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("[memory]") && err.contains("*-memory"),
            "{err}"
        );
        std::fs::remove_file(path).unwrap();
        let weights = TuningFlags {
            low_level_weights: Some(SkillWeights([0.1; 5])),
            ..TuningFlags::default()
        };
        let tuning = Tuning::resolve(None, &weights).unwrap();
        assert!(tuning.check_used_by(&[method("ec-hrl")]).is_err());
        assert!(tuning.check_used_by(&[method("low-level-route")]).is_ok());
        let path = write("shield-off", "[shield]\nenabled = false\n");
        let tuning = Tuning::resolve(Some(&path), &TuningFlags::default()).unwrap();
        assert_eq!(tuning.options.shield, None);
        let err = tuning
            .check_used_by(&[method("dwa-route")])
            .unwrap_err()
            .to_string();
        assert!(err.contains("[shield]") && err.contains("learned"), "{err}");
        std::fs::remove_file(path).unwrap();
        // Nothing given: nothing to check.
        assert!(Tuning::default().check_used_by(&[method("dwa")]).is_ok());
    }

    #[test]
    fn a_walker_model_is_read_from_beside_the_config_and_a_missing_one_is_named() {
        use bench::walker_motion::{FEATURE_NAMES, HORIZONS_S, OUTPUTS};
        let model = format!(
            r#"{{"features": {FEATURE_NAMES:?}, "horizons_s": {HORIZONS_S:?}, "outputs": [{}]}}"#,
            [r#"{"baseline": 0.0, "trees": []}"#; OUTPUTS].join(", ")
        );
        let model_file = format!("walker-model-{}.json", std::process::id());
        std::fs::write(std::env::temp_dir().join(&model_file), model).unwrap();
        let path = write(
            "walker-model",
            &format!("[shield]\nhorizon_s = 7.0\nwalker_model = \"{model_file}\"\n"),
        );
        let tuning = Tuning::resolve(Some(&path), &TuningFlags::default()).unwrap();
        assert!(tuning.options.walker_model.is_some());
        assert_eq!(tuning.options.shield.unwrap().horizon_s, 7.0);
        std::fs::remove_file(std::env::temp_dir().join(&model_file)).unwrap();
        let err = Tuning::resolve(Some(&path), &TuningFlags::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("shield.walker_model") && err.contains(&model_file),
            "{err}"
        );
        // A filter that is off reads no model.
        let off = write(
            "walker-model-off",
            "[shield]\nenabled = false\nwalker_model = \"no-such-model.json\"\n",
        );
        let tuning = Tuning::resolve(Some(&off), &TuningFlags::default()).unwrap();
        assert!(tuning.options.walker_model.is_none() && tuning.options.shield.is_none());
        std::fs::remove_file(path).unwrap();
        std::fs::remove_file(off).unwrap();
    }

    #[test]
    fn flag_values_out_of_bounds_name_the_flag() {
        let cases = [
            (
                TuningFlags {
                    route_lookahead: Some(f32::NAN),
                    ..TuningFlags::default()
                },
                "--route-lookahead",
            ),
            (
                TuningFlags {
                    route_lookahead: Some(1e9),
                    ..TuningFlags::default()
                },
                "--route-lookahead",
            ),
            (
                TuningFlags {
                    turn_in_place: Some(Some(200.0)),
                    ..TuningFlags::default()
                },
                "--turn-in-place",
            ),
        ];
        for (flags, flag) in cases {
            let err = Tuning::resolve(None, &flags).unwrap_err().to_string();
            assert!(err.starts_with(flag), "{err}");
        }
    }

    #[test]
    fn the_shipped_defaults_file_holds_the_defaults() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/eval/defaults.toml");
        let tuning = Tuning::resolve(Some(&file), &TuningFlags::default()).unwrap();
        let defaults = MethodOptions {
            // The file states the learned drivers' lookahead explicitly.
            lookahead_m: Some(crate::methods::LEARNED_LOOKAHEAD_M),
            ..MethodOptions::default()
        };
        assert_eq!(tuning.options, defaults);
        assert!(tuning.check_used_by(&[method("low-level-memory")]).is_ok());
    }

    #[test]
    fn every_shipped_evaluation_config_loads() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/eval");
        let mut loaded = 0;
        for entry in std::fs::read_dir(&folder).unwrap() {
            let file = entry.unwrap().path();
            if file.extension().is_some_and(|e| e == "toml") {
                let tuning = Tuning::resolve(Some(&file), &TuningFlags::default());
                assert!(tuning.is_ok(), "{}: {:?}", file.display(), tuning.err());
                loaded += 1;
            }
        }
        assert!(loaded >= 2, "{loaded} configs in {}", folder.display());
        let prior = folder.join("memory-unseen-prior.toml");
        let tuning = Tuning::resolve(Some(&prior), &TuningFlags::default()).unwrap();
        assert!(tuning.options.memory.unseen_prior.is_some());
        let walker = folder.join("crowd-shield-walker-model.toml");
        let tuning = Tuning::resolve(Some(&walker), &TuningFlags::default()).unwrap();
        assert!(tuning.options.walker_model.is_some());
    }

    #[test]
    fn mutated_evaluation_configs_load_or_name_the_file_never_panic() {
        use rand::{RngExt, SeedableRng};
        let shipped = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/eval/defaults.toml"),
        )
        .unwrap();
        let hostile = [
            "0",
            "-1",
            "1e30",
            "-1e30",
            "nan",
            "inf",
            "4294967296",
            "\"x\"",
            "[]",
            "[1, 2, 3, 4, 5, 6]",
            "true",
            "1e-30",
        ];
        let values: Vec<(usize, usize)> = shipped
            .match_indices(" = ")
            .map(|(i, _)| {
                let start = i + 3;
                let end = start + shipped[start..].find(['\n', '#']).unwrap_or(0);
                (start, end)
            })
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..200 {
            let (start, end) = values[rng.random_range(0..values.len())];
            let with = hostile[rng.random_range(0..hostile.len())];
            let text = format!("{}{with} {}", &shipped[..start], &shipped[end..]);
            let path = write(&format!("sweep-{case}"), &text);
            match Tuning::resolve(Some(&path), &TuningFlags::default()) {
                Ok(tuning) => {
                    accepted += 1;
                    let o = tuning.options;
                    assert!(o.lookahead_m.is_none_or(|m| m.is_finite() && m > 0.0));
                    assert!(o.memory.validate().is_ok());
                }
                Err(e) => {
                    refused += 1;
                    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
                }
            }
            std::fs::remove_file(path).unwrap();
        }
        assert!(
            accepted > 0 && refused > 0,
            "{accepted} accepted, {refused} refused"
        );
    }

    #[test]
    fn weights_need_five_numbers_in_range() {
        assert!(SkillWeights::checked(&[0.1; 5]).is_ok());
        assert!(
            SkillWeights::checked(&[0.1; 4])
                .unwrap_err()
                .contains("4 given")
        );
        assert!(SkillWeights::checked(&[0.1, 0.1, 0.1, 0.1, f32::NAN]).is_err());
        assert!(SkillWeights::checked(&[0.1, 0.1, 0.1, 0.1, -0.1]).is_err());
    }
}
