//! The registry of navigation methods `nav-eval` knows, and how each one is loaded.
//!
//! To add a learned method, give its loader in [`Method::load`]; the model file name is
//! [`Method::model_file`] inside the models folder.

use bench::dwa::{DwaConfig, DwaConfigError};
use bench::dwa_controller::DwaFactory;
use bench::learned::{LearnedDriver, LearnedFactory, RotationShim, RotationShimError};
use bench::recovery::StuckRecovery;
use bench::runner::ControllerFactory;
use clap::ValueEnum;
use hrl::config::Stage;
use hrl::controller::{BaselineController, LowLevelController, Navigator};
use hrl::model::ModelCard;
use hrl::weights::SkillWeights;
use nav_sim::config::EnvConfig;
use nav_sim::env::Observation;
use nav_sim::explored::{ExplorerConfig, ExplorerError};
use nav_sim::route::LookaheadError;
use std::path::{Path, PathBuf};

/// The low-level policy file that the hierarchical methods drive, inside the models folder.
pub const LOW_LEVEL_FILE: &str = "low_level.policy";

/// A navigation method of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, ValueEnum)]
pub enum Method {
    /// EC-HRL, the paper's method (needs a trained model).
    #[value(name = "ec-hrl")]
    EcHrl,
    /// HRL (Lee et al. 2023), the hierarchical baseline (needs a trained model).
    #[value(name = "hrl")]
    Hrl,
    /// The dynamic window approach (no model).
    #[value(name = "dwa")]
    Dwa,
    /// DWA steering along a route that A* found on the map at the start (no model; uses the
    /// map and the robot's pose, as a global and a local planner with localisation do).
    #[value(name = "dwa-route")]
    DwaRoute,
    /// LONG (Long et al. 2018), a learned end-to-end baseline (needs a trained model).
    #[value(name = "long")]
    Long,
    /// GRING (Guldenring et al.), a learned end-to-end baseline (needs a trained model).
    #[value(name = "gring")]
    Gring,
    /// The low level alone with every skill weight at 0.1, the middle of its range: what
    /// the hierarchy would do without a high level (evaluated only when named).
    #[value(name = "low-level")]
    LowLevel,
    /// HRL as the local controller under the A* route: its goal input is the point
    /// [`LEARNED_ROUTE_LOOKAHEAD_M`] ahead on the route, as `dwa-route` (evaluated only when
    /// named).
    #[value(name = "hrl-route")]
    HrlRoute,
    /// EC-HRL as the local controller under the A* route (evaluated only when named).
    #[value(name = "ec-hrl-route")]
    EcHrlRoute,
    /// The low level alone (every skill weight at 0.1) as the local controller under the A*
    /// route (evaluated only when named).
    #[value(name = "low-level-route")]
    LowLevelRoute,
    /// HRL as the local controller under routes planned on the robot's memory of its own
    /// scans: no map, unknown space taken as free, a new route every second
    /// ([`nav_sim::explored`]; evaluated only when named).
    #[value(name = "hrl-memory")]
    HrlMemory,
    /// EC-HRL under routes planned on the robot's memory of its own scans (evaluated only
    /// when named).
    #[value(name = "ec-hrl-memory")]
    EcHrlMemory,
    /// The low level alone (every skill weight at 0.1) under routes planned on the robot's
    /// memory of its own scans (evaluated only when named).
    #[value(name = "low-level-memory")]
    LowLevelMemory,
}

/// How far ahead on its route [`Method::DwaRoute`] steers, in metres.
pub const ROUTE_LOOKAHEAD_M: f32 = 1.5;

/// How far ahead on its route [`Method::EcHrlRoute`] and [`Method::HrlRoute`] steer, in
/// metres (chosen on the validation suite, docs/RESULTS.md).
pub const LEARNED_ROUTE_LOOKAHEAD_M: f32 = 2.0;

/// The learned route methods turn in place once the route's point lies more than this many
/// degrees off their heading, by default (chosen on the validation suite, docs/RESULTS.md).
pub const TURN_ABOVE_DEG: f32 = 45.0;

/// Steps (1 s) a recovery holds the escape that moved a stuck robot (`--stuck-recovery`).
pub const RECOVERY_HOLD_STEPS: u32 = 5;

/// A turn in place ends once the route's point lies within this many degrees of the heading.
pub const TURN_STOP_DEG: f32 = 20.0;

/// How the methods are set up: how those that follow routes follow them, the skill weights
/// of the low level alone, and whether the learned ones recover when stuck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodOptions {
    /// Metres ahead on the route to steer for, in place of each method's default.
    pub lookahead_m: Option<f32>,
    /// The learned route methods (`hrl-route`, `ec-hrl-route`, `low-level-route`) turn in
    /// place while the route's point lies more than this many degrees off their heading
    /// (until within [`TURN_STOP_DEG`]; [`RotationShim`]); `None`: they never do.
    pub turn_above_deg: Option<f32>,
    /// The scan memory and its routes, for the `*-memory` methods.
    pub memory: ExplorerConfig,
    /// The fixed skill weights of the `low-level*` methods.
    pub low_level_weights: SkillWeights,
    /// How the learned methods get their robot moving again once it is stuck (`None`: they
    /// do not).
    pub recovery: Option<StuckRecovery>,
}

impl Default for MethodOptions {
    fn default() -> Self {
        Self {
            lookahead_m: None,
            turn_above_deg: Some(TURN_ABOVE_DEG),
            memory: ExplorerConfig::default(),
            low_level_weights: SkillWeights(FIXED_WEIGHTS),
            recovery: None,
        }
    }
}

/// Which routes a learned controller steers along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RouteGuide {
    /// None: it steers for the goal (the paper's mapless methods).
    None,
    /// The route planned on the map, steering this many metres ahead on it.
    Map(f32),
    /// Routes planned on its memory of its own scans, this many metres ahead, with these
    /// settings.
    Memory(f32, ExplorerConfig),
}

/// The skill weights of [`Method::LowLevel`] and its route variants unless set otherwise.
pub const FIXED_WEIGHTS: [f32; 5] = [0.1; 5];

/// Why a method cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum MethodError {
    /// Its model file does not exist.
    #[error("{method}: model file {} not found", path.display())]
    ModelMissing {
        /// Display name of the method.
        method: &'static str,
        /// Where the model was looked for.
        path: PathBuf,
    },
    /// The method's settings are unusable.
    #[error("{method}: {cause}")]
    Settings {
        /// Display name of the method.
        method: &'static str,
        /// What is wrong.
        cause: DwaConfigError,
    },
    /// Its route lookahead is unusable.
    #[error("{method}: {cause}")]
    Lookahead {
        /// Display name of the method.
        method: &'static str,
        /// What is wrong.
        cause: LookaheadError,
    },
    /// Its scan memory is unusable.
    #[error("{method}: {cause}")]
    Memory {
        /// Display name of the method.
        method: &'static str,
        /// What is wrong.
        cause: ExplorerError,
    },
    /// Its turn in place is unusable.
    #[error("{method}: {cause}")]
    TurnInPlace {
        /// Display name of the method.
        method: &'static str,
        /// What is wrong.
        cause: RotationShimError,
    },
    /// The model files exist but cannot be used.
    #[error("{method}: {problem}")]
    Model {
        /// Display name of the method.
        method: &'static str,
        /// What is wrong (names the file).
        problem: String,
    },
}

impl Method {
    /// Every method, in the order of the tables (the paper's, then the ablation).
    pub const ALL: [Method; 13] = [
        Method::Gring,
        Method::Long,
        Method::Dwa,
        Method::DwaRoute,
        Method::Hrl,
        Method::EcHrl,
        Method::LowLevel,
        Method::HrlRoute,
        Method::EcHrlRoute,
        Method::LowLevelRoute,
        Method::HrlMemory,
        Method::EcHrlMemory,
        Method::LowLevelMemory,
    ];

    /// Whether `nav-eval` evaluates the method when no method is named (the paper's).
    pub fn by_default(self) -> bool {
        !matches!(
            self,
            Method::LowLevel
                | Method::HrlRoute
                | Method::EcHrlRoute
                | Method::LowLevelRoute
                | Method::HrlMemory
                | Method::EcHrlMemory
                | Method::LowLevelMemory
        )
    }

    /// How far ahead on the run's route the method steers by default, for the methods that
    /// follow routes.
    pub fn route_lookahead_m(self) -> Option<f32> {
        match self {
            Method::DwaRoute => Some(ROUTE_LOOKAHEAD_M),
            Method::HrlRoute
            | Method::EcHrlRoute
            | Method::LowLevelRoute
            | Method::HrlMemory
            | Method::EcHrlMemory
            | Method::LowLevelMemory => Some(LEARNED_ROUTE_LOOKAHEAD_M),
            _ => None,
        }
    }

    /// Whether the method plans its routes on its memory of its own scans (no map).
    pub fn plans_on_memory(self) -> bool {
        matches!(
            self,
            Method::HrlMemory | Method::EcHrlMemory | Method::LowLevelMemory
        )
    }

    /// The name used in tables.
    pub fn label(self) -> &'static str {
        match self {
            Method::EcHrl => "EC-HRL",
            Method::Hrl => "HRL",
            Method::Dwa => "DWA",
            Method::DwaRoute => "DWA + A* route",
            Method::Long => "LONG",
            Method::Gring => "GRING",
            Method::LowLevel => "Low level (w = 0.1)",
            Method::HrlRoute => "HRL + A* route",
            Method::EcHrlRoute => "EC-HRL + A* route",
            Method::LowLevelRoute => "Low level (w = 0.1) + A* route",
            Method::HrlMemory => "HRL + scan memory",
            Method::EcHrlMemory => "EC-HRL + scan memory",
            Method::LowLevelMemory => "Low level (w = 0.1) + scan memory",
        }
    }

    /// The name used in tables when the `low-level*` methods run with `weights`: the
    /// [`Method::label`], with the weights in place of `w = 0.1` when they are not
    /// [`FIXED_WEIGHTS`].
    pub fn label_with(self, weights: &SkillWeights) -> String {
        let label = self.label();
        if !self.has_fixed_weights() || weights.0 == FIXED_WEIGHTS {
            return label.to_string();
        }
        let listed: Vec<String> = weights.0.iter().map(|w| format!("{w}")).collect();
        label.replace("w = 0.1", &format!("w = [{}]", listed.join(", ")))
    }

    /// Whether the method is the low level alone under fixed skill weights.
    fn has_fixed_weights(self) -> bool {
        matches!(
            self,
            Method::LowLevel | Method::LowLevelRoute | Method::LowLevelMemory
        )
    }

    /// Its name on the command line and in file names.
    pub fn slug(self) -> &'static str {
        match self {
            Method::EcHrl => "ec-hrl",
            Method::Hrl => "hrl",
            Method::Dwa => "dwa",
            Method::DwaRoute => "dwa-route",
            Method::Long => "long",
            Method::Gring => "gring",
            Method::LowLevel => "low-level",
            Method::HrlRoute => "hrl-route",
            Method::EcHrlRoute => "ec-hrl-route",
            Method::LowLevelRoute => "low-level-route",
            Method::HrlMemory => "hrl-memory",
            Method::EcHrlMemory => "ec-hrl-memory",
            Method::LowLevelMemory => "low-level-memory",
        }
    }

    /// The file name of its trained model inside the models folder, if it needs one.
    pub fn model_file(self) -> Option<&'static str> {
        match self {
            Method::EcHrl | Method::EcHrlRoute | Method::EcHrlMemory => Some("ec_hrl.policy"),
            Method::Hrl | Method::HrlRoute | Method::HrlMemory => Some("hrl.policy"),
            Method::Long => Some("long.policy"),
            Method::Gring => Some("gring.policy"),
            Method::LowLevel | Method::LowLevelRoute | Method::LowLevelMemory => {
                Some(LOW_LEVEL_FILE)
            }
            Method::Dwa | Method::DwaRoute => None,
        }
    }

    /// The stage whose policy its model file must hold, if it needs one.
    pub fn stage(self) -> Option<Stage> {
        match self {
            Method::EcHrl | Method::EcHrlRoute | Method::EcHrlMemory => Some(Stage::EcHrl),
            Method::Hrl | Method::HrlRoute | Method::HrlMemory => Some(Stage::Hrl),
            Method::Long => Some(Stage::Long),
            Method::Gring => Some(Stage::Gring),
            Method::LowLevel | Method::LowLevelRoute | Method::LowLevelMemory => {
                Some(Stage::LowLevel)
            }
            Method::Dwa | Method::DwaRoute => None,
        }
    }

    /// A factory of this method's controllers, reading its model from `models` if it has one,
    /// set up as `options` says (a route method's lookahead, when not given there, is its
    /// [`Method::route_lookahead_m`]).
    pub fn load(
        self,
        models: &Path,
        options: &MethodOptions,
    ) -> Result<Box<dyn ControllerFactory<Observation>>, MethodError> {
        let lookahead = self
            .route_lookahead_m()
            .map(|m| options.lookahead_m.unwrap_or(m));
        let Some(file) = self.model_file() else {
            let factory = match lookahead {
                Some(m) => DwaFactory::following_routes(DwaConfig::default(), m),
                None => DwaFactory::new(DwaConfig::default()),
            };
            let factory = factory.map_err(|cause| MethodError::Settings {
                method: self.label(),
                cause,
            })?;
            return Ok(Box::new(factory));
        };
        let path = models.join(file);
        if !path.is_file() {
            return Err(MethodError::ModelMissing {
                method: self.label(),
                path,
            });
        }
        let model_error = |e: &dyn std::fmt::Display| MethodError::Model {
            method: self.label(),
            problem: e.to_string(),
        };
        // A policy copied over another method's file must not run under that name.
        let card = ModelCard::load_beside(&path).map_err(|e| model_error(&e))?;
        if Some(card.stage) != self.stage() {
            return Err(model_error(&format!(
                "{} holds a {} policy",
                path.display(),
                card.stage
            )));
        }
        let turn_above = lookahead.and(options.turn_above_deg);
        let guide = match lookahead {
            None => RouteGuide::None,
            Some(m) if self.plans_on_memory() => RouteGuide::Memory(m, options.memory),
            Some(m) => RouteGuide::Map(m),
        };
        self.learned_factory(
            &path,
            &models.join(LOW_LEVEL_FILE),
            guide,
            turn_above,
            options.low_level_weights,
            options.recovery,
        )
    }

    /// The mapless method whose policy a training stage writes.
    pub fn of_stage(stage: Stage) -> Self {
        match stage {
            Stage::EcHrl => Method::EcHrl,
            Stage::Hrl => Method::Hrl,
            Stage::LowLevel => Method::LowLevel,
            Stage::Long => Method::Long,
            Stage::Gring => Method::Gring,
        }
    }

    /// A factory of this learned method's controllers from the policy at `path` (with the
    /// low level at `low` under a high level, or alone under `weights`), steering along the
    /// routes of `guide`, and then turning in place while the route's point lies more than
    /// `turn_above_deg` degrees off the heading, and recovering as `recovery` says, when
    /// given.
    pub fn learned_factory(
        self,
        path: &Path,
        low: &Path,
        guide: RouteGuide,
        turn_above_deg: Option<f32>,
        weights: SkillWeights,
        recovery: Option<StuckRecovery>,
    ) -> Result<Box<dyn ControllerFactory<Observation>>, MethodError> {
        let model_error = |e: &dyn std::fmt::Display| MethodError::Model {
            method: self.label(),
            problem: e.to_string(),
        };
        let device = sac::DeviceChoice::Flex
            .device()
            .map_err(|e| model_error(&e))?;
        match self {
            Method::EcHrl
            | Method::Hrl
            | Method::LowLevel
            | Method::EcHrlRoute
            | Method::HrlRoute
            | Method::LowLevelRoute
            | Method::EcHrlMemory
            | Method::HrlMemory
            | Method::LowLevelMemory => {
                let navigator = if self.has_fixed_weights() {
                    let low =
                        LowLevelController::load(path, &device).map_err(|e| model_error(&e))?;
                    Navigator::with_fixed_weights(low, weights)
                } else {
                    Navigator::load_hierarchy(path, low, &device).map_err(|e| model_error(&e))?
                };
                let factory =
                    match guide {
                        RouteGuide::None => LearnedFactory::new(navigator),
                        RouteGuide::Map(m) => LearnedFactory::following_routes(navigator, m)
                            .map_err(|cause| MethodError::Lookahead {
                                method: self.label(),
                                cause,
                            })?,
                        RouteGuide::Memory(m, memory) => {
                            LearnedFactory::exploring(navigator, m, memory).map_err(|cause| {
                                MethodError::Memory {
                                    method: self.label(),
                                    cause,
                                }
                            })?
                        }
                    };
                let factory = match turn_above_deg {
                    None => factory,
                    Some(start) => {
                        let shim =
                            RotationShim::for_robot(&EnvConfig::default(), start, TURN_STOP_DEG)
                                .map_err(|cause| MethodError::TurnInPlace {
                                    method: self.label(),
                                    cause,
                                })?;
                        factory.with_rotation_shim(shim)
                    }
                };
                Ok(boxed(factory, recovery))
            }
            Method::Long | Method::Gring => {
                let controller =
                    BaselineController::load(path, &device).map_err(|e| model_error(&e))?;
                Ok(boxed(LearnedFactory::new(controller), recovery))
            }
            Method::Dwa | Method::DwaRoute => {
                Err(model_error(&"a model-free method has no policy"))
            }
        }
    }
}

/// `factory`, recovering as `recovery` says when given, as a factory of controllers.
fn boxed<D: LearnedDriver>(
    factory: LearnedFactory<D>,
    recovery: Option<StuckRecovery>,
) -> Box<dyn ControllerFactory<Observation>> {
    match recovery {
        Some(recovery) => Box::new(factory.with_recovery(recovery)),
        None => Box::new(factory),
    }
}

/// A method chosen for an evaluation, with its name in tables and its controllers.
pub struct SelectedMethod {
    /// The method.
    pub method: Method,
    /// Its name in tables ([`Method::label_with`] its options' weights).
    pub label: String,
    /// Its controllers.
    pub factory: Box<dyn ControllerFactory<Observation>>,
}

impl SelectedMethod {
    /// `method` loaded from `models` as `options` say.
    fn load(method: Method, models: &Path, options: &MethodOptions) -> Result<Self, MethodError> {
        Ok(Self {
            method,
            label: method.label_with(&options.low_level_weights),
            factory: method.load(models, options)?,
        })
    }
}

/// The methods chosen for an evaluation, in table order.
pub type Selected = Vec<SelectedMethod>;

/// The methods to evaluate: those named, each of which must load, or, when none is named,
/// every method that loads; the others are returned as warnings. The methods are set up as
/// `options` say.
pub fn select(
    named: &[Method],
    models: &Path,
    options: &MethodOptions,
) -> Result<(Selected, Vec<MethodError>), MethodError> {
    let mut chosen = Vec::new();
    let mut skipped = Vec::new();
    if named.is_empty() {
        for m in Method::ALL.into_iter().filter(|m| m.by_default()) {
            match SelectedMethod::load(m, models, options) {
                Ok(selected) => chosen.push(selected),
                Err(e) => skipped.push(e),
            }
        }
    } else {
        let mut unique = named.to_vec();
        unique.sort_by_key(|m| Method::ALL.iter().position(|a| a == m));
        unique.dedup();
        for m in unique {
            chosen.push(SelectedMethod::load(m, models, options)?);
        }
    }
    Ok((chosen, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unnamed_methods_without_models_are_skipped_named_ones_fail() {
        let models = Path::new("no-such-models-folder");
        let (chosen, skipped) = select(&[], models, &MethodOptions::default()).unwrap();
        let chosen: Vec<Method> = chosen.iter().map(|s| s.method).collect();
        assert_eq!(chosen, [Method::Dwa, Method::DwaRoute]);
        assert_eq!(skipped.len(), 4);
        let err = select(
            &[Method::Dwa, Method::EcHrl],
            models,
            &MethodOptions::default(),
        )
        .err()
        .unwrap();
        let text = err.to_string();
        assert!(
            text.contains("EC-HRL") && text.contains("ec_hrl.policy"),
            "{text}"
        );
    }

    #[test]
    fn slugs_are_the_command_line_names() {
        for m in Method::ALL {
            let value = m.to_possible_value().unwrap();
            assert_eq!(value.get_name(), m.slug());
        }
    }

    #[test]
    fn the_low_level_ablation_runs_only_when_named() {
        let models = Path::new("no-such-models-folder");
        let (_, skipped) = select(&[], models, &MethodOptions::default()).unwrap();
        assert!(skipped.iter().all(|e| !e.to_string().contains("Low level")));
        let err = select(&[Method::LowLevel], models, &MethodOptions::default())
            .err()
            .unwrap();
        assert!(err.to_string().contains("low_level.policy"), "{err}");
    }

    #[test]
    fn a_model_file_of_another_method_is_rejected() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let dir = std::env::temp_dir().join(format!("nav-eval-swap-{}", std::process::id()));
        let swaps = [
            (Method::Long, "gring", "gring"),
            (Method::Gring, "long", "long"),
            (Method::EcHrl, "hrl", "hrl"),
            (Method::Hrl, "ec_hrl", "ec_hrl"),
            (Method::LowLevel, "hrl", "hrl"),
            (Method::EcHrlRoute, "hrl", "hrl"),
            (Method::HrlRoute, "ec_hrl", "ec_hrl"),
        ];
        for (method, from, stage) in swaps {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::copy(shipped.join(LOW_LEVEL_FILE), dir.join(LOW_LEVEL_FILE)).unwrap();
            std::fs::copy(
                shipped.join("low_level.card.json"),
                dir.join("low_level.card.json"),
            )
            .unwrap();
            let file = method.model_file().unwrap().trim_end_matches(".policy");
            for ext in ["policy", "card.json"] {
                std::fs::copy(
                    shipped.join(format!("{from}.{ext}")),
                    dir.join(format!("{file}.{ext}")),
                )
                .unwrap();
            }
            let err = method
                .load(&dir, &MethodOptions::default())
                .err()
                .unwrap()
                .to_string();
            assert!(
                err.contains(&format!("{file}.policy")) && err.contains(stage),
                "{method:?}: {err}"
            );
            assert!(
                method.load(&shipped, &MethodOptions::default()).is_ok(),
                "{method:?}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn route_methods_load_the_hierarchy_and_check_their_lookahead_and_turn() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let options = |lookahead_m, turn_above_deg| MethodOptions {
            lookahead_m,
            turn_above_deg,
            ..MethodOptions::default()
        };
        let load_error =
            |m: Method, route: &MethodOptions| m.load(&shipped, route).err().unwrap().to_string();
        for m in [
            Method::EcHrlRoute,
            Method::HrlRoute,
            Method::LowLevelRoute,
            Method::EcHrlMemory,
            Method::HrlMemory,
            Method::LowLevelMemory,
        ] {
            assert!(!m.by_default());
            assert!(m.load(&shipped, &MethodOptions::default()).is_ok());
            assert!(m.load(&shipped, &options(None, None)).is_ok());
            let err = load_error(m, &options(Some(-1.0), None));
            assert!(
                err.contains(m.label()) && err.contains("lookahead"),
                "{err}"
            );
            for bad in [TURN_STOP_DEG, 181.0, f32::NAN] {
                let err = load_error(m, &options(None, Some(bad)));
                assert!(
                    err.contains(m.label()) && err.contains("turning in place"),
                    "{err}"
                );
            }
        }
        // The memory methods check their memory's settings.
        let mut bad_memory = MethodOptions::default();
        bad_memory.memory.replan_every = 0;
        let err = load_error(Method::EcHrlMemory, &bad_memory);
        assert!(
            err.contains("EC-HRL") && err.contains("replan_every"),
            "{err}"
        );
        assert!(Method::EcHrlRoute.load(&shipped, &bad_memory).is_ok());
        // Mapless methods follow no route: the route options do not concern them.
        assert!(
            Method::EcHrl
                .load(&shipped, &options(Some(-1.0), Some(f32::NAN)))
                .is_ok()
        );
    }

    #[test]
    fn named_methods_come_in_table_order_once() {
        let (chosen, _) = select(
            &[Method::Dwa, Method::Dwa],
            Path::new("."),
            &MethodOptions::default(),
        )
        .unwrap();
        assert_eq!(chosen.len(), 1);
    }

    #[test]
    fn the_low_level_runs_under_the_weights_it_is_given_and_says_so() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let weights = SkillWeights([0.0, 0.2, 0.1, 0.1, 0.05]);
        let options = MethodOptions {
            low_level_weights: weights,
            ..MethodOptions::default()
        };
        for method in [
            Method::LowLevel,
            Method::LowLevelRoute,
            Method::LowLevelMemory,
        ] {
            let [chosen] = select(&[method], &shipped, &options)
                .unwrap()
                .0
                .try_into()
                .ok()
                .unwrap();
            assert_eq!(chosen.factory.make().skill_weights(), Some(weights.0));
            assert!(
                chosen.label.contains("w = [0, 0.2, 0.1, 0.1, 0.05]"),
                "{}",
                chosen.label
            );
            let default = method.label_with(&SkillWeights(FIXED_WEIGHTS));
            assert_eq!(default, method.label());
        }
        let [ec_hrl] = select(&[Method::EcHrl], &shipped, &options)
            .unwrap()
            .0
            .try_into()
            .ok()
            .unwrap();
        assert_eq!(ec_hrl.label, "EC-HRL");
    }
}
