//! The setup of one experiment: its scenario and the command line's overrides, resolved and
//! checked once, before the first step, into the settings every phase takes. No phase reads
//! the scenario again, and an override passes the same rules as the scenario key it stands
//! for (an error names both).

use super::record::Plan;
use crate::analysis::keel::KeelScene;
use crate::dynamics::Numerics;
use crate::scenario::{LoadError, Scenario, ScenarioError};
use crate::scene::Boundary;
use crate::settings::{GenerationSettings, PunchSettings, RapierSettings};
use crate::world::World;

/// The command line's overrides of a scenario, each standing for one scenario key.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--friction`: `punch.friction`, the block μ of the punch.
    pub friction: Option<f64>,
}

impl Overrides {
    /// The overrides a plan carries.
    pub fn of(plan: &Plan) -> Self {
        match plan {
            Plan::Punch { friction, .. } | Plan::Crosscheck { friction, .. } => Overrides { friction: *friction },
            Plan::Generate | Plan::Full => Overrides::default(),
        }
    }

    /// Writes the overrides into the scenario's keys.
    fn apply(&self, scenario: &mut Scenario) {
        if let (Some(mu), Some(punch)) = (self.friction, scenario.punch.as_mut()) {
            punch.friction = Some(mu);
        }
    }

    /// The command-line flag that set `key`, if one did.
    fn flag_of(&self, key: &str) -> Option<&'static str> {
        (key == "punch.friction" && self.friction.is_some()).then_some("--friction")
    }
}

/// A scenario resolved for one plan: every part the plan uses, checked.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The scenario file as messages name it.
    pub name: String,
    /// The scenario with the overrides written in (it builds the world).
    pub scenario: Scenario,
    pub numerics: Numerics,
    /// `[rubble]`'s generation settings (also those of a re-settle before the punch).
    pub generation: Option<GenerationSettings>,
    /// `[punch]` with the overrides; `None` for a plan that only generates.
    pub punch: Option<PunchSettings>,
    /// `[rapier]`, for a rapier punch.
    pub rapier: Option<RapierSettings>,
    /// The pool, sheet and indenter a keel is measured against, where the scenario has them.
    pub keel_scene: Option<KeelScene>,
}

impl Setup {
    /// Resolves the scenario `text` (named `name` in messages) for `plan`: what the plan
    /// needs must be there (a `[rubble]` to generate, a `[punch]` to punch) and valid.
    pub fn resolve(text: &str, name: &str, plan: &Plan) -> Result<Setup, LoadError> {
        let overrides = Overrides::of(plan);
        let mut scenario = Scenario::parse(text, name)?;
        overrides.apply(&mut scenario);
        let named = |e: ScenarioError| -> LoadError {
            match overrides.flag_of(&e.key) {
                Some(flag) => ScenarioError {
                    key: format!("{flag} (for {})", e.key),
                    ..e
                }
                .into(),
                None => e.into(),
            }
        };
        let physics = scenario.physics(name).map_err(named)?;
        let numerics = scenario.numerics(name).map_err(named)?;
        let generation = scenario.generation(name, &physics).map_err(named)?.map(|(_, g)| g);
        let generates = matches!(plan, Plan::Generate | Plan::Full);
        if generates && generation.is_none() {
            return Err(missing(
                name,
                "rubble",
                "the plan generates a rubble, which needs a [rubble] section",
            ));
        }
        let punch = if matches!(plan, Plan::Generate) {
            None
        } else {
            let p = scenario.punch_settings(name).map_err(named)?;
            if p.is_none() {
                return Err(missing(
                    name,
                    "punch",
                    "the plan punches, which needs a [punch] section",
                ));
            }
            p
        };
        // `[rapier]` is checked whichever engine runs: a bad key is refused now, not in a
        // later cross-check of the same scenario.
        let rapier_settings = scenario.rapier_settings(name).map_err(named)?;
        let rapier = matches!(plan, Plan::Crosscheck { .. }).then_some(rapier_settings);
        let keel_scene = scenario.keel_scene(name).ok();
        Ok(Setup {
            name: name.to_string(),
            scenario,
            numerics,
            generation,
            punch,
            rapier,
            keel_scene,
        })
    }

    /// The punch settings (resolved for a punch plan).
    pub fn punch(&self) -> &PunchSettings {
        self.punch
            .as_ref()
            .expect("a punch plan's setup has [punch] (Setup::resolve)")
    }

    /// The boundaries of the scene with the indenter drawn as a polygon of `polygon_sides`
    /// (a saved rubble keeps the number it was made with).
    pub fn boundaries(&self, polygon_sides: usize) -> Result<Vec<Boundary>, LoadError> {
        let numerics = Numerics {
            polygon_sides,
            ..self.numerics
        };
        Ok(self.scenario.boundaries(&self.name, &numerics)?)
    }

    /// Refuses a `punch.delta_max_m` beyond the reach of the rubble `w` about to be punched
    /// (a saved rubble, or a fresh release, whose blocks only float up from where they start):
    /// an indenter whose bottom would pass below every block has nothing left to push. The
    /// error names the bound and the simulated time the punch would take.
    pub fn check_reach(&self, w: &World) -> Result<(), LoadError> {
        let Some(p) = &self.punch else { return Ok(()) };
        let Some((bottom_y0, motion)) = w.boundaries.iter().find_map(|b| match &b.kind {
            crate::scene::BoundaryKind::Indenter { bottom_y0, motion, .. } => Some((*bottom_y0, *motion)),
            _ => None,
        }) else {
            return Ok(());
        };
        let lowest = (0..w.bodies.len())
            .flat_map(|j| w.block_vertices(j).iter().map(|v| v.y))
            .fold(f64::INFINITY, f64::min);
        let reach = bottom_y0 - lowest;
        if p.delta_max <= reach {
            return Ok(());
        }
        Err(ScenarioError {
            file: self.name.clone(),
            key: "punch.delta_max_m".into(),
            value: p.delta_max.to_string(),
            allowed: format!(
                "must be at most {reach:.3} m, the rubble's reach: its lowest block lies {reach:.3} m below the indenter's bottom (the punch would take {:.4e} s simulated at indenter.speed_m_s = {})",
                motion.time_to_reach(p.delta_max),
                motion.speed
            ),
        }
        .into())
    }

    /// A fresh world of the scenario (blocks laid out for release, or as listed).
    pub fn build(&self) -> Result<World, LoadError> {
        Ok(self.scenario.build(&self.name)?.0)
    }
}

fn missing(name: &str, key: &str, allowed: &str) -> LoadError {
    ScenarioError {
        file: name.to_string(),
        key: key.to_string(),
        value: "missing".to_string(),
        allowed: allowed.to_string(),
    }
    .into()
}
