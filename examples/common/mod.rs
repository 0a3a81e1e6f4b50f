//! What the example scenes share: their command line. Included by each with
//! `#[path = "common/mod.rs"] mod common;`. Each uses a part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::str::FromStr;

use pliant::math::Real;

/// The command line of an example: `--help` prints `help` and exits; a bad value prints the
/// error and exits with status 2.
pub struct Cli {
    args: pico_args::Arguments,
    help: &'static str,
}

impl Cli {
    pub fn new(help: &'static str) -> Self {
        let mut args = pico_args::Arguments::from_env();
        if args.contains(["-h", "--help"]) {
            print!("{help}");
            std::process::exit(0);
        }
        Self { args, help }
    }

    fn fail(&self, message: String) -> ! {
        eprintln!("error: {message}\n\n{}", self.help);
        std::process::exit(2)
    }

    /// Whether the flag `--name` is given.
    pub fn flag(&mut self, name: &'static str) -> bool {
        self.args.contains(name)
    }

    /// The value of `--name`, if given.
    pub fn opt<T: FromStr>(&mut self, name: &'static str) -> Option<T>
    where
        T::Err: std::fmt::Display,
    {
        match self.args.opt_value_from_str(name) {
            Ok(v) => v,
            Err(e) => self.fail(e.to_string()),
        }
    }

    /// The value of `--name`, one of `choices` (`None` when not given).
    pub fn choice(&mut self, name: &'static str, choices: &[&str]) -> Option<String> {
        let v: Option<String> = self.opt(name);
        if let Some(v) = &v {
            if !choices.contains(&v.as_str()) {
                self.fail(format!("unknown {name} {v} ({})", choices.join("|")));
            }
        }
        v
    }

    /// `--seconds S` (simulated time), `default` when not given.
    pub fn seconds(&mut self, default: Real) -> Real {
        self.opt("--seconds").unwrap_or(default)
    }

    /// `--out DIR`, `out/<scene>` when not given.
    pub fn out(&mut self, scene: &str) -> PathBuf {
        self.opt("--out")
            .unwrap_or_else(|| PathBuf::from(format!("out/{scene}")))
    }

    /// Refuses what is left over.
    pub fn finish(self) {
        let help = self.help;
        let rest = self.args.finish();
        if !rest.is_empty() {
            eprintln!("error: unexpected arguments {rest:?}\n\n{help}");
            std::process::exit(2);
        }
    }
}

#[cfg(feature = "cloth")]
impl Cli {
    /// `--solver implicit|pbd` (default implicit) and `--iterations N` (default the solver's
    /// own): the cloth solver and its name.
    pub fn cloth_solver(&mut self) -> (pliant::cloth::ClothSolver, &'static str) {
        use pliant::cloth::ClothSolver;
        let (solver, name) = match self.choice("--solver", &["implicit", "pbd"]).as_deref() {
            Some("pbd") => (ClothSolver::pbd(), "pbd"),
            _ => (ClothSolver::implicit(), "implicit"),
        };
        match self.opt::<u32>("--iterations") {
            Some(n) => (solver.with_iterations(n), name),
            None => (solver, name),
        }
    }
}

#[cfg(feature = "fem")]
impl Cli {
    /// `--material stvk|stvk-svd|neo-hookean|corotated`, `default` when not given.
    pub fn fem_model(&mut self, default: pliant::fem::Model) -> pliant::fem::Model {
        use pliant::fem::Model;
        let names = ["stvk", "stvk-svd", "neo-hookean", "corotated"];
        match self.choice("--material", &names).as_deref() {
            Some("stvk") => Model::StVkGreen,
            Some("stvk-svd") => Model::StVk,
            Some("neo-hookean") => Model::NeoHookean,
            Some("corotated") => Model::Corotated,
            _ => default,
        }
    }
}

/// Runs a scene, printing its error and exiting with status 1 on failure.
pub fn run(scene: impl FnOnce() -> Result<(), pliant::PliantError>) {
    if let Err(e) = scene() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
