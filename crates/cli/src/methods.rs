//! The navigation methods `nav-eval` knows, and how each one is loaded.
//!
//! A method is a [`Driver`] (what turns observations into commands: EC-HRL, HRL, the low
//! level alone, LONG, GRING, DWA) under a [`Guide`] (what it steers for: the goal, the A*
//! route on the map, or routes on its memory of its own scans). Each has one table here,
//! [`DRIVERS`] and [`GUIDES`]; the names of every method are derived from them. To add a
//! driver, add its variant and its row; [`Driver::factory`] says how its policy is loaded.

use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock};

use bench::dwa::{DwaConfig, DwaConfigError};
use bench::dwa_controller::DwaFactory;
use bench::learned::{LearnedDriver, LearnedFactory, RotationShim, RotationShimError};
use bench::recovery::StuckRecovery;
use bench::runner::ControllerFactory;
use bench::shield::{Shield, ShieldConfig, ShieldConfigError};
use bench::walker_motion::WalkerModel;
use clap::ValueEnum;
use clap::builder::PossibleValue;
use hrl::config::Stage;
use hrl::controller::{BaselineController, LowLevelController, Navigator};
use hrl::model::ModelCard;
use hrl::weights::SkillWeights;
use nav_plan::explored::{ExplorerConfig, ExplorerError};
use nav_plan::route::LookaheadError;
use nav_sim::config::EnvConfig;
use nav_sim::env::Observation;
use serde::Deserialize;

/// The low-level policy file that the hierarchical methods drive, inside the models folder.
pub const LOW_LEVEL_FILE: &str = "low_level.policy";

/// What turns a method's observations into commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Driver {
    /// GRING (Guldenring et al.), a learned end-to-end baseline.
    Gring,
    /// LONG (Long et al. 2018), a learned end-to-end baseline.
    Long,
    /// The dynamic window approach (no model).
    Dwa,
    /// HRL (Lee et al. 2023): the high level without EC features over the low level.
    Hrl,
    /// EC-HRL, the paper's method: the high level with EC features over the low level.
    EcHrl,
    /// EC-HRL-T, beyond the paper: the EC-HRL high level that also reads the temporal EC
    /// features (how the scan changed since the previous one), over the low level.
    EcHrlT,
    /// The low level alone under fixed skill weights: the hierarchy without a high level.
    LowLevel,
}

/// How a driver is named and what it loads.
#[derive(Debug)]
pub struct DriverSpec {
    /// The driver.
    pub driver: Driver,
    /// Its name on the command line, and the start of its methods' names.
    pub name: &'static str,
    /// Its name in tables.
    pub label: &'static str,
    /// Its policy file inside the models folder and the training stage that writes it
    /// (`None`: a model-free driver).
    pub model: Option<(&'static str, Stage)>,
    /// Whether it reads the low level's policy as well (a high level).
    pub over_low_level: bool,
}

/// Every driver, in the order of the tables.
pub const DRIVERS: [DriverSpec; 7] = [
    DriverSpec {
        driver: Driver::Gring,
        name: "gring",
        label: "GRING",
        model: Some(("gring.policy", Stage::Gring)),
        over_low_level: false,
    },
    DriverSpec {
        driver: Driver::Long,
        name: "long",
        label: "LONG",
        model: Some(("long.policy", Stage::Long)),
        over_low_level: false,
    },
    DriverSpec {
        driver: Driver::Dwa,
        name: "dwa",
        label: "DWA",
        model: None,
        over_low_level: false,
    },
    DriverSpec {
        driver: Driver::Hrl,
        name: "hrl",
        label: "HRL",
        model: Some(("hrl.policy", Stage::Hrl)),
        over_low_level: true,
    },
    DriverSpec {
        driver: Driver::EcHrl,
        name: "ec-hrl",
        label: "EC-HRL",
        model: Some(("ec_hrl.policy", Stage::EcHrl)),
        over_low_level: true,
    },
    DriverSpec {
        driver: Driver::EcHrlT,
        name: "ec-hrl-t",
        label: "EC-HRL-T",
        model: Some(("ec_hrl_t.policy", Stage::EcHrlT)),
        over_low_level: true,
    },
    DriverSpec {
        driver: Driver::LowLevel,
        name: "low-level",
        label: "Low level",
        model: Some((LOW_LEVEL_FILE, Stage::LowLevel)),
        over_low_level: false,
    },
];

/// What a method's driver steers for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Guide {
    /// The goal itself (the paper's mapless methods).
    Goal,
    /// A point ahead on the route A* found on the map at the start (a global planner with
    /// localisation).
    Route,
    /// A point ahead on routes planned on the robot's memory of its own scans: no map,
    /// unknown space taken as free ([`nav_plan::explored`]).
    Memory,
}

/// How a guide is named.
#[derive(Debug)]
pub struct GuideSpec {
    /// The guide.
    pub guide: Guide,
    /// Appended to the driver's name on the command line.
    pub suffix: &'static str,
    /// Appended to the driver's label in tables.
    pub label: &'static str,
}

/// Every guide, in the order of the tables.
pub const GUIDES: [GuideSpec; 3] = [
    GuideSpec {
        guide: Guide::Goal,
        suffix: "",
        label: "",
    },
    GuideSpec {
        guide: Guide::Route,
        suffix: "-route",
        label: " + A* route",
    },
    GuideSpec {
        guide: Guide::Memory,
        suffix: "-memory",
        label: " + scan memory",
    },
];

/// How far ahead on its route DWA steers by default, in metres.
pub const DWA_LOOKAHEAD_M: f32 = 1.5;

/// How far ahead on their routes the learned drivers steer by default, in metres (chosen on
/// the validation suite, docs/RESULTS.md).
pub const LEARNED_LOOKAHEAD_M: f32 = 2.0;

/// The skill weights of the low level alone unless set otherwise: every weight at 0.1, the
/// middle of its range.
pub const FIXED_WEIGHTS: [f32; 5] = [0.1; 5];

impl Driver {
    /// Its row of [`DRIVERS`].
    pub fn spec(self) -> &'static DriverSpec {
        &DRIVERS[self as usize]
    }

    /// Whether it is a trained policy (every driver but DWA).
    pub fn is_learned(self) -> bool {
        self.spec().model.is_some()
    }

    /// The driver whose policy a training stage writes.
    pub fn of_stage(stage: Stage) -> Self {
        match stage {
            Stage::EcHrl => Driver::EcHrl,
            Stage::EcHrlT => Driver::EcHrlT,
            Stage::Hrl => Driver::Hrl,
            Stage::LowLevel => Driver::LowLevel,
            Stage::Long => Driver::Long,
            Stage::Gring => Driver::Gring,
        }
    }

    /// How far ahead on a route it steers by default, in metres.
    pub fn default_lookahead_m(self) -> f32 {
        if self.is_learned() {
            LEARNED_LOOKAHEAD_M
        } else {
            DWA_LOOKAHEAD_M
        }
    }

    /// A factory of this learned driver's controllers from the policy at `path` (with the
    /// low level at `low` under a high level, or alone under `weights`), steering for what
    /// `guide` gives, with the `wrappers` given around the policy. `label` names the method
    /// in errors.
    pub fn factory(
        self,
        label: &str,
        path: &Path,
        low: &Path,
        guide: GuideSetup,
        weights: SkillWeights,
        wrappers: Wrappers,
    ) -> Result<Box<dyn ControllerFactory<Observation>>, MethodError> {
        let model_error = |e: &dyn std::fmt::Display| MethodError::Model {
            method: label.to_string(),
            problem: e.to_string(),
        };
        let device = sac::DeviceChoice::Flex
            .device()
            .map_err(|e| model_error(&e))?;
        let setup = Setup {
            label,
            guide,
            wrappers,
        };
        match self {
            Driver::Hrl | Driver::EcHrl | Driver::EcHrlT => {
                let navigator =
                    Navigator::load_hierarchy(path, low, &device).map_err(|e| model_error(&e))?;
                setup.factory(navigator)
            }
            Driver::LowLevel => {
                let low = LowLevelController::load(path, &device).map_err(|e| model_error(&e))?;
                setup.factory(Navigator::with_fixed_weights(low, weights))
            }
            Driver::Long | Driver::Gring => {
                let controller =
                    BaselineController::load(path, &device).map_err(|e| model_error(&e))?;
                setup.factory(controller)
            }
            Driver::Dwa => Err(model_error(&"a model-free method has no policy")),
        }
    }
}

/// What a learned controller steers for, with the settings of its guide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GuideSetup {
    /// The goal (the paper's mapless methods).
    Goal,
    /// The route planned on the map, steering this many metres ahead on it.
    Route(f32),
    /// Routes planned on its memory of its own scans, this many metres ahead, with these
    /// settings.
    Memory(f32, ExplorerConfig),
}

/// What a learned driver's commands pass through on their way to the robot, each when
/// given: the turn in place toward a route point far off the heading, the stuck recovery, and
/// the safety filter against the movers of the scan (last).
#[derive(Debug, Clone, Default)]
pub struct Wrappers {
    /// The turn in place (only for controllers that follow routes).
    pub shim: Option<RotationShim>,
    /// The stuck recovery.
    pub recovery: Option<StuckRecovery>,
    /// The safety filter.
    pub shield: Option<Shield>,
}

/// How a loaded learned driver is wrapped into a factory of controllers.
struct Setup<'a> {
    label: &'a str,
    guide: GuideSetup,
    wrappers: Wrappers,
}

impl Setup<'_> {
    fn factory<D: LearnedDriver>(
        self,
        driver: D,
    ) -> Result<Box<dyn ControllerFactory<Observation>>, MethodError> {
        let method = || self.label.to_string();
        let mut factory =
            match self.guide {
                GuideSetup::Goal => LearnedFactory::new(driver),
                GuideSetup::Route(m) => {
                    LearnedFactory::following_routes(driver, m).map_err(|cause| {
                        MethodError::Lookahead {
                            method: method(),
                            cause,
                        }
                    })?
                }
                GuideSetup::Memory(m, memory) => LearnedFactory::exploring(driver, m, memory)
                    .map_err(|cause| MethodError::Memory {
                        method: method(),
                        cause,
                    })?,
            };
        let Wrappers {
            shim,
            recovery,
            shield,
        } = self.wrappers;
        if let Some(shim) = shim {
            factory = factory.with_rotation_shim(shim);
        }
        if let Some(recovery) = recovery {
            factory = factory.with_recovery(recovery);
        }
        if let Some(shield) = shield {
            factory = factory.with_shield(shield);
        }
        Ok(Box::new(factory))
    }
}

/// A navigation method: a driver under a guide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Method {
    /// What turns observations into commands.
    pub driver: Driver,
    /// What it steers for.
    pub guide: Guide,
}

/// The methods `nav-eval` evaluates when none is named: the paper's comparison, and DWA
/// along the A* route.
pub const DEFAULT_METHODS: [Method; 6] = [
    Method::of(Driver::Gring, Guide::Goal),
    Method::of(Driver::Long, Guide::Goal),
    Method::of(Driver::Dwa, Guide::Goal),
    Method::of(Driver::Dwa, Guide::Route),
    Method::of(Driver::Hrl, Guide::Goal),
    Method::of(Driver::EcHrl, Guide::Goal),
];

/// Number of methods: every driver under every guide but DWA under the scan memory.
const METHOD_COUNT: usize = DRIVERS.len() * GUIDES.len() - 1;

/// The names of [`Method::ALL`] on the command line, derived once.
static NAMES: LazyLock<Vec<String>> = LazyLock::new(|| {
    Method::ALL
        .iter()
        .map(|m| format!("{}{}", m.driver.spec().name, m.guide.spec().suffix))
        .collect()
});

impl Guide {
    /// Its row of [`GUIDES`].
    pub fn spec(self) -> &'static GuideSpec {
        &GUIDES[self as usize]
    }

    /// Whether it steers along routes (from the map or from memory).
    pub fn follows_routes(self) -> bool {
        self != Guide::Goal
    }
}

impl Method {
    /// `driver` under `guide`.
    pub const fn of(driver: Driver, guide: Guide) -> Self {
        Self { driver, guide }
    }

    /// Every method, in the order of the tables: the flat drivers (GRING, LONG, DWA) each
    /// under every guide, then the hierarchy's drivers under one guide after another.
    pub const ALL: [Method; METHOD_COUNT] = {
        let drivers = [
            Driver::Gring,
            Driver::Long,
            Driver::Dwa,
            Driver::Hrl,
            Driver::EcHrl,
            Driver::EcHrlT,
            Driver::LowLevel,
        ];
        let guides = [Guide::Goal, Guide::Route, Guide::Memory];
        let mut all = [Method::of(Driver::Dwa, Guide::Goal); METHOD_COUNT];
        let mut n = 0;
        // Flat drivers, driver by driver.
        let mut d = 0;
        while d < 3 {
            let mut g = 0;
            while g < guides.len() {
                let m = Method::of(drivers[d], guides[g]);
                if m.is_supported() {
                    all[n] = m;
                    n += 1;
                }
                g += 1;
            }
            d += 1;
        }
        // The hierarchy's drivers, guide by guide.
        let mut g = 0;
        while g < guides.len() {
            let mut d = 3;
            while d < drivers.len() {
                all[n] = Method::of(drivers[d], guides[g]);
                n += 1;
                d += 1;
            }
            g += 1;
        }
        all
    };

    /// Whether the pair exists: DWA has no scan-memory guide.
    const fn is_supported(self) -> bool {
        !matches!((self.driver, self.guide), (Driver::Dwa, Guide::Memory))
    }

    /// Its position in [`Method::ALL`] (the table order).
    pub fn position(self) -> usize {
        Method::ALL
            .iter()
            .position(|&m| m == self)
            .expect("every method is in ALL")
    }

    /// Its name on the command line and in file names (`ec-hrl-route`).
    pub fn name(self) -> &'static str {
        &NAMES[self.position()]
    }

    /// Its name in tables, with the skill weights of the low level alone (`Low level (w =
    /// 0.1) + A* route`).
    pub fn label(self, weights: &SkillWeights) -> String {
        let driver = self.driver.spec().label;
        let guide = self.guide.spec().label;
        if self.driver != Driver::LowLevel {
            return format!("{driver}{guide}");
        }
        let [first, ..] = weights.0;
        let w = if weights.0.iter().all(|&x| x == first) {
            format!("{first}")
        } else {
            let listed: Vec<String> = weights.0.iter().map(|w| format!("{w}")).collect();
            format!("[{}]", listed.join(", "))
        };
        format!("{driver} (w = {w}){guide}")
    }

    /// Its name in tables under the default weights.
    pub fn default_label(self) -> String {
        self.label(&SkillWeights(FIXED_WEIGHTS))
    }

    /// A factory of this method's controllers, reading its model from `models` if it has one,
    /// set up as `options` say.
    pub fn load(
        self,
        models: &Path,
        options: &MethodOptions,
    ) -> Result<Box<dyn ControllerFactory<Observation>>, MethodError> {
        self.load_with_needs(models, options)
            .map(|(factory, _)| factory)
    }

    /// [`Method::load`], with what its policy needs of the simulator.
    fn load_with_needs(
        self,
        models: &Path,
        options: &MethodOptions,
    ) -> Result<(Box<dyn ControllerFactory<Observation>>, EnvNeeds), MethodError> {
        let label = self.label(&options.low_level_weights);
        let lookahead = options
            .lookahead_m
            .unwrap_or(self.driver.default_lookahead_m());
        let Some((file, stage)) = self.driver.spec().model else {
            let factory = match self.guide {
                Guide::Goal => DwaFactory::new(DwaConfig::default()),
                Guide::Route => DwaFactory::following_routes(DwaConfig::default(), lookahead),
                Guide::Memory => return Err(MethodError::Unsupported { method: label }),
            };
            return factory
                .map(|f| {
                    (
                        Box::new(f) as Box<dyn ControllerFactory<Observation>>,
                        EnvNeeds::default(),
                    )
                })
                .map_err(|cause| MethodError::Settings {
                    method: label,
                    cause,
                });
        };
        let path = models.join(file);
        if !path.is_file() {
            return Err(MethodError::ModelMissing {
                method: label,
                path,
            });
        }
        // A policy copied over another method's file must not run under that name.
        let card = ModelCard::load_beside(&path).map_err(|e| MethodError::Model {
            method: label.clone(),
            problem: e.to_string(),
        })?;
        if card.stage != stage {
            return Err(MethodError::Model {
                method: label,
                problem: format!("{} holds a {} policy", path.display(), card.stage),
            });
        }
        let guide = match self.guide {
            Guide::Goal => GuideSetup::Goal,
            Guide::Route => GuideSetup::Route(lookahead),
            Guide::Memory => GuideSetup::Memory(lookahead, options.memory),
        };
        let shim = match options.turn_in_place {
            Some(turn) if self.guide.follows_routes() => Some(
                RotationShim::for_robot(&EnvConfig::default(), turn.above_deg, turn.below_deg)
                    .map_err(|cause| MethodError::TurnInPlace {
                        method: label.clone(),
                        cause,
                    })?,
            ),
            _ => None,
        };
        let shield = options
            .shield_for(&EnvConfig::default(), card.robot.v_min)
            .map_err(|cause| MethodError::Shield {
                method: label.clone(),
                cause,
            })?;
        let wrappers = Wrappers {
            shim,
            recovery: options.recovery.map(|r| r.backing_up_to(card.robot.v_min)),
            shield,
        };
        let factory = self.driver.factory(
            &label,
            &path,
            &models.join(LOW_LEVEL_FILE),
            guide,
            options.low_level_weights,
            wrappers,
        )?;
        let needs = EnvNeeds {
            v_min: card.robot.v_min,
            scans: card.observation.scans_needed(),
        };
        Ok((factory, needs))
    }
}

impl ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &Method::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.name()))
    }
}

/// The learned route methods turn in place once the route's point lies more than this many
/// degrees off their heading, by default (chosen on the validation suite, docs/RESULTS.md).
pub const TURN_ABOVE_DEG: f32 = 45.0;

/// A turn in place ends once the route's point lies within this many degrees of the heading,
/// by default.
pub const TURN_BELOW_DEG: f32 = 20.0;

/// Steps (1 s) a recovery holds the escape that moved a stuck robot, by default.
pub const RECOVERY_HOLD_STEPS: u32 = 5;

/// Turning in place toward a route point far off the heading ([`bench::learned::RotationShim`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurnInPlace {
    /// Turning starts once the point lies more than this many degrees off the heading.
    pub above_deg: f32,
    /// It ends once the point lies within this many degrees.
    pub below_deg: f32,
}

impl Default for TurnInPlace {
    fn default() -> Self {
        Self {
            above_deg: TURN_ABOVE_DEG,
            below_deg: TURN_BELOW_DEG,
        }
    }
}

/// How the methods are set up: how those that follow routes follow them, the skill weights
/// of the low level alone, and whether the learned ones recover when stuck.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodOptions {
    /// Metres ahead on the route to steer for, in place of each driver's default.
    pub lookahead_m: Option<f32>,
    /// How the learned methods that follow routes turn in place toward a route point far
    /// off their heading (`None`: they never do).
    pub turn_in_place: Option<TurnInPlace>,
    /// The scan memory and its routes, for the `*-memory` methods.
    pub memory: ExplorerConfig,
    /// The fixed skill weights of the `low-level*` methods.
    pub low_level_weights: SkillWeights,
    /// How the learned methods get their robot moving again once it is stuck (`None`: they
    /// do not).
    pub recovery: Option<StuckRecovery>,
    /// How the learned methods' commands are checked against where the movers of the scan
    /// are going (`None`: they are not).
    pub shield: Option<ShieldConfig>,
    /// The safety filter's learned prediction of the walks of the scan's tracks (`None`:
    /// constant velocity).
    pub walker_model: Option<Arc<WalkerModel>>,
}

impl MethodOptions {
    /// The safety filter of these options for `robot` (backing up to `v_min`), with the
    /// walker model where one is given; `None` without `shield`.
    pub fn shield_for(
        &self,
        robot: &EnvConfig,
        v_min: f32,
    ) -> Result<Option<Shield>, ShieldConfigError> {
        self.shield
            .map(|config| {
                let shield = Shield::for_robot(config, robot, v_min)?;
                Ok(match &self.walker_model {
                    Some(model) => shield.with_walker_model(Arc::clone(model)),
                    None => shield,
                })
            })
            .transpose()
    }
}

impl Default for MethodOptions {
    fn default() -> Self {
        Self {
            lookahead_m: None,
            turn_in_place: Some(TurnInPlace::default()),
            memory: ExplorerConfig::default(),
            low_level_weights: SkillWeights(FIXED_WEIGHTS),
            recovery: None,
            shield: None,
            walker_model: None,
        }
    }
}

/// Why a method cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum MethodError {
    /// Its model file does not exist.
    #[error("{method}: model file {} not found", path.display())]
    ModelMissing {
        /// Name of the method in tables.
        method: String,
        /// Where the model was looked for.
        path: PathBuf,
    },
    /// The method's settings are unusable.
    #[error("{method}: {cause}")]
    Settings {
        /// Name of the method in tables.
        method: String,
        /// What is wrong.
        cause: DwaConfigError,
    },
    /// Its route lookahead is unusable.
    #[error("{method}: {cause}")]
    Lookahead {
        /// Name of the method in tables.
        method: String,
        /// What is wrong.
        cause: LookaheadError,
    },
    /// Its scan memory is unusable.
    #[error("{method}: {cause}")]
    Memory {
        /// Name of the method in tables.
        method: String,
        /// What is wrong.
        cause: ExplorerError,
    },
    /// Its turn in place is unusable.
    #[error("{method}: {cause}")]
    TurnInPlace {
        /// Name of the method in tables.
        method: String,
        /// What is wrong.
        cause: RotationShimError,
    },
    /// Its safety filter's settings are unusable.
    #[error("{method}: shield {cause}")]
    Shield {
        /// Name of the method in tables.
        method: String,
        /// What is wrong.
        cause: ShieldConfigError,
    },
    /// The driver has no such guide.
    #[error("{method}: no such method (DWA has no scan-memory guide)")]
    Unsupported {
        /// Name of the method in tables.
        method: String,
    },
    /// The model files exist but cannot be used.
    #[error("{method}: {problem}")]
    Model {
        /// Name of the method in tables.
        method: String,
        /// What is wrong (names the file).
        problem: String,
    },
}

/// A method chosen for an evaluation, with its name in tables and its controllers.
pub struct SelectedMethod {
    /// The method.
    pub method: Method,
    /// Its name in tables ([`Method::label`] under its options' weights).
    pub label: String,
    /// Its controllers.
    pub factory: Box<dyn ControllerFactory<Observation>>,
    /// What its policy needs of the simulator.
    pub needs: EnvNeeds,
}

/// What a method's policy needs of the simulator it runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvNeeds {
    /// The smallest forward speed it may command (m/s; below 0 for a policy trained to back
    /// up, `RobotLimits::v_min`).
    pub v_min: f32,
    /// Scans its observations must carry (`ObservationConfig::scans_needed`).
    pub scans: usize,
}

impl Default for EnvNeeds {
    /// A forward-only method that reads the current scan alone.
    fn default() -> Self {
        Self {
            v_min: 0.0,
            scans: 1,
        }
    }
}

impl SelectedMethod {
    /// `method` loaded from `models` as `options` say.
    fn load(method: Method, models: &Path, options: &MethodOptions) -> Result<Self, MethodError> {
        let (factory, needs) = method.load_with_needs(models, options)?;
        Ok(Self {
            method,
            label: method.label(&options.low_level_weights),
            factory,
            needs,
        })
    }
}

/// The methods chosen for an evaluation, in table order.
pub type Selected = Vec<SelectedMethod>;

/// The simulator settings an evaluation of `methods` runs under: the defaults, with a robot
/// that can back up as far as the method that may back up furthest and observations that
/// carry as many scans as the method that needs most. A method's policy never commands less
/// than its own `v_min`, so a forward-only method drives as before.
pub fn eval_env_config(methods: &Selected) -> EnvConfig {
    let mut config = EnvConfig::default();
    for m in methods {
        config.robot.v_min = config.robot.v_min.min(m.needs.v_min);
        config.scan_history = config.scan_history.max(m.needs.scans);
    }
    config
}

/// The methods an evaluation asks for: those named, once each, in table order, or
/// [`DEFAULT_METHODS`] when none is named.
pub fn requested(named: &[Method]) -> Vec<Method> {
    if named.is_empty() {
        return DEFAULT_METHODS.to_vec();
    }
    let mut unique = named.to_vec();
    unique.sort_by_key(|m| m.position());
    unique.dedup();
    unique
}

/// The methods to evaluate: those named, each of which must load, or, when none is named,
/// every default method that loads; the others are returned as warnings. The methods are
/// set up as `options` say.
pub fn select(
    named: &[Method],
    models: &Path,
    options: &MethodOptions,
) -> Result<(Selected, Vec<MethodError>), MethodError> {
    let mut chosen = Vec::new();
    let mut skipped = Vec::new();
    for m in requested(named) {
        match SelectedMethod::load(m, models, options) {
            Ok(selected) => chosen.push(selected),
            Err(e) if named.is_empty() => skipped.push(e),
            Err(e) => return Err(e),
        }
    }
    Ok((chosen, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn method(name: &str) -> Method {
        Method::from_str(name, false).unwrap()
    }

    #[test]
    fn the_tables_are_indexed_by_their_enums() {
        for (i, spec) in DRIVERS.iter().enumerate() {
            assert_eq!(spec.driver as usize, i);
        }
        for (i, spec) in GUIDES.iter().enumerate() {
            assert_eq!(spec.guide as usize, i);
        }
    }

    #[test]
    fn names_and_labels_are_derived_from_driver_and_guide() {
        let cases = [
            ("ec-hrl", "EC-HRL"),
            ("dwa-route", "DWA + A* route"),
            ("low-level", "Low level (w = 0.1)"),
            ("hrl-memory", "HRL + scan memory"),
            ("low-level-route", "Low level (w = 0.1) + A* route"),
            ("long-memory", "LONG + scan memory"),
        ];
        for (name, label) in cases {
            let m = method(name);
            assert_eq!(m.name(), name);
            assert_eq!(m.default_label(), label);
        }
        assert_eq!(Method::ALL.len(), 20);
        assert!(Method::from_str("dwa-memory", false).is_err());
        let mut names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), Method::ALL.len());
    }

    #[test]
    fn the_table_order_puts_the_flat_drivers_first_then_the_hierarchy_guide_by_guide() {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(
            names,
            [
                "gring",
                "gring-route",
                "gring-memory",
                "long",
                "long-route",
                "long-memory",
                "dwa",
                "dwa-route",
                "hrl",
                "ec-hrl",
                "ec-hrl-t",
                "low-level",
                "hrl-route",
                "ec-hrl-route",
                "ec-hrl-t-route",
                "low-level-route",
                "hrl-memory",
                "ec-hrl-memory",
                "ec-hrl-t-memory",
                "low-level-memory",
            ]
        );
    }

    #[test]
    fn unnamed_methods_without_models_are_skipped_named_ones_fail() {
        let models = Path::new("no-such-models-folder");
        let (chosen, skipped) = select(&[], models, &MethodOptions::default()).unwrap();
        let chosen: Vec<&str> = chosen.iter().map(|s| s.method.name()).collect();
        assert_eq!(chosen, ["dwa", "dwa-route"]);
        assert_eq!(skipped.len(), 4);
        assert!(skipped.iter().all(|e| !e.to_string().contains("Low level")));
        let err = select(
            &[method("dwa"), method("ec-hrl")],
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
        let err = select(&[method("low-level")], models, &MethodOptions::default())
            .err()
            .unwrap();
        assert!(err.to_string().contains("low_level.policy"), "{err}");
    }

    #[test]
    fn a_model_file_of_another_method_is_rejected() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let dir = std::env::temp_dir().join(format!("nav-eval-swap-{}", std::process::id()));
        let swaps = [
            ("long", "gring"),
            ("gring", "long"),
            ("ec-hrl", "hrl"),
            ("hrl", "ec_hrl"),
            ("low-level", "hrl"),
            ("ec-hrl-route", "hrl"),
            ("hrl-route", "ec_hrl"),
        ];
        for (name, from) in swaps {
            let m = method(name);
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            for ext in ["policy", "card.json"] {
                let low = format!("low_level.{ext}");
                std::fs::copy(shipped.join(&low), dir.join(&low)).unwrap();
            }
            let (file, _) = m.driver.spec().model.unwrap();
            let file = file.trim_end_matches(".policy");
            for ext in ["policy", "card.json"] {
                std::fs::copy(
                    shipped.join(format!("{from}.{ext}")),
                    dir.join(format!("{file}.{ext}")),
                )
                .unwrap();
            }
            let err = m
                .load(&dir, &MethodOptions::default())
                .err()
                .unwrap()
                .to_string();
            assert!(
                err.contains(&format!("{file}.policy")) && err.contains(from),
                "{name}: {err}"
            );
            assert!(
                m.load(&shipped, &MethodOptions::default()).is_ok(),
                "{name}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn guided_methods_load_and_check_their_lookahead_and_turn() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let options = |lookahead_m, turn_in_place| MethodOptions {
            lookahead_m,
            turn_in_place,
            ..MethodOptions::default()
        };
        let load_error =
            |m: Method, o: &MethodOptions| m.load(&shipped, o).err().unwrap().to_string();
        let turn = |above_deg| {
            Some(TurnInPlace {
                above_deg,
                ..TurnInPlace::default()
            })
        };
        for m in Method::ALL.into_iter().filter(|m| m.guide.follows_routes()) {
            let label = m.default_label();
            // EC-HRL-T ships with the crowd models only; where they are not (yet) shipped,
            // loading it names the missing file.
            let shipped = if m.driver == Driver::EcHrlT {
                let crowds = shipped.join("crowds");
                if !crowds.join("ec_hrl_t.policy").is_file() {
                    let err = m.load(&crowds, &MethodOptions::default()).err().unwrap();
                    assert!(matches!(err, MethodError::ModelMissing { .. }), "{err}");
                    continue;
                }
                crowds
            } else {
                shipped.clone()
            };
            let load_error =
                |m: Method, o: &MethodOptions| m.load(&shipped, o).err().unwrap().to_string();
            assert!(
                m.load(&shipped, &MethodOptions::default()).is_ok(),
                "{label}"
            );
            assert!(m.load(&shipped, &options(None, None)).is_ok(), "{label}");
            let err = load_error(m, &options(Some(-1.0), None));
            assert!(err.contains(&label) && err.contains("lookahead"), "{err}");
            if m.driver.is_learned() {
                for bad in [20.0, 181.0, f32::NAN] {
                    let err = load_error(m, &options(None, turn(bad)));
                    assert!(
                        err.contains(&label) && err.contains("turning in place"),
                        "{err}"
                    );
                }
            }
        }
        // The memory methods check their memory's settings.
        let mut bad_memory = MethodOptions::default();
        bad_memory.memory.replan_every = 0;
        let err = load_error(method("ec-hrl-memory"), &bad_memory);
        assert!(
            err.contains("EC-HRL") && err.contains("replan_every"),
            "{err}"
        );
        assert!(method("ec-hrl-route").load(&shipped, &bad_memory).is_ok());
        // Mapless methods follow no route: the route options do not concern them.
        assert!(
            method("ec-hrl")
                .load(&shipped, &options(Some(-1.0), turn(f32::NAN)))
                .is_ok()
        );
    }

    #[test]
    fn named_methods_come_in_table_order_once() {
        let named = [method("ec-hrl-route"), method("dwa"), method("dwa")];
        let order: Vec<&str> = requested(&named).iter().map(|m| m.name()).collect();
        assert_eq!(order, ["dwa", "ec-hrl-route"]);
    }

    #[test]
    fn the_low_level_runs_under_the_weights_it_is_given_and_says_so() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let weights = SkillWeights([0.0, 0.2, 0.1, 0.1, 0.05]);
        let options = MethodOptions {
            low_level_weights: weights,
            ..MethodOptions::default()
        };
        for name in ["low-level", "low-level-route", "low-level-memory"] {
            let (chosen, _) = select(&[method(name)], &shipped, &options).unwrap();
            let [chosen] = chosen.try_into().ok().unwrap();
            assert_eq!(chosen.factory.make().skill_weights(), Some(weights.0));
            assert!(
                chosen.label.contains("w = [0, 0.2, 0.1, 0.1, 0.05]"),
                "{}",
                chosen.label
            );
        }
        let (chosen, _) = select(&[method("ec-hrl")], &shipped, &options).unwrap();
        assert_eq!(chosen[0].label, "EC-HRL");
    }
}
