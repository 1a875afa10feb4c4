//! The one shape of a study: a request that runs into its record ([`Study`]), and the list of
//! the studies ([`for_each_study!`](crate::for_each_study)), which the Python package walks to
//! offer each study as one generic function.
//!
//! A new study is one file (its request, with every default in its `Default`, its report and
//! `impl Study`) plus its line in [`for_each_study!`](crate::for_each_study).

use super::request::{ControllerSource, PlantSource, Setup};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A study: a typed request (`serde`, every default in its `Default`, each field a setting of
/// the command and a keyword of the Python function) whose [`report`](Study::report) is the
/// record of the command's `--json`.
pub trait Study: Default + Serialize + DeserializeOwned + Send + 'static {
    /// The command (`nmp compare`) and the Python function (`nmp.compare`).
    const NAME: &'static str;
    /// The record of `nmp NAME --json`.
    type Report: Serialize + Send + 'static;

    /// Runs the study into its record.
    fn report(&self) -> Result<Self::Report, crate::Error>;

    /// The plant, reference and sampling period, where the study takes them (the Python
    /// package sets a plant or a reference object there).
    fn setup_mut(&mut self) -> Option<&mut Setup> {
        None
    }

    /// The controller, where the study takes one.
    fn controller_mut(&mut self) -> Option<&mut Option<ControllerSource>> {
        None
    }

    /// The plant the loop runs on instead of the model, where the study takes one.
    fn true_plant_mut(&mut self) -> Option<&mut Option<PlantSource>> {
        None
    }
}

use super::fit::{FitReport, FitRequest};
use super::frf::{FrfReport, FrfRequest};
use super::learn::{LearnReport, LearnRequest};
use super::request::{
    AdviseReport, AdviseRequest, CompareReport, CompareRequest, RobustReport, RobustRequest,
    SimulateReport, SimulateRequest, SweepReport, SweepRequest,
};
use super::{
    CasesReport, CasesRequest, MrffReport, MrffRequest, PneumaticReport, PneumaticRequest,
    TablesReport, TablesRequest, WaveReport, WaveRequest,
};

/// A study whose request holds its setup at `$($s).+` and its controller at `$($c).+`.
macro_rules! study {
    ($t:ty, $name:literal, $report:ty, |$r:ident| $run:expr
        $(, setup: $($s:ident).+)? $(, controller: $($c:ident).+)? $(, true_plant: $($p:ident).+)?) => {
        impl Study for $t {
            const NAME: &'static str = $name;
            type Report = $report;
            fn report(&self) -> Result<$report, crate::Error> {
                let $r = self;
                $run
            }
            $(fn setup_mut(&mut self) -> Option<&mut Setup> {
                Some(&mut self.$($s).+)
            })?
            $(fn controller_mut(&mut self) -> Option<&mut Option<ControllerSource>> {
                Some(&mut self.$($c).+)
            })?
            $(fn true_plant_mut(&mut self) -> Option<&mut Option<PlantSource>> {
                Some(&mut self.$($p).+)
            })?
        }
    };
}

study!(SimulateRequest, "simulate", SimulateReport, |r| Ok(r.run()?.report),
    setup: design.setup, controller: feedback_settings.controller, true_plant: true_plant);
study!(CompareRequest, "compare", CompareReport, |r| Ok(r.run()?.report),
    setup: setup, controller: feedback_settings.controller);
study!(AdviseRequest, "advise", AdviseReport, |r| Ok(r.run()?.report),
    setup: setup, controller: controller);
study!(SweepRequest, "sweep", SweepReport, |r| Ok(r.run(&|| {})?.report),
    setup: setup, controller: controller);
study!(RobustRequest, "robust", RobustReport,
    |r| Ok(r.run(&|_, _| -> Box<dyn crate::robust::Progress> { Box::new(|| {}) })?.report),
    setup: setup, controller: feedback_settings.controller);
study!(LearnRequest, "learn", LearnReport, |r| r.run(),
    setup: design.setup, controller: feedback_settings.controller, true_plant: true_plant);
study!(MrffRequest, "mrff", MrffReport, |r| Ok(r.run()?.report), setup: setup);
study!(WaveRequest, "wave", WaveReport, |r| Ok(r.run()?.report));
study!(PneumaticRequest, "pneumatic", PneumaticReport, |r| Ok(r
    .run()?
    .report));
study!(TablesRequest, "tables", TablesReport, |r| Ok(r.run()?.report),
    setup: setup, controller: controller);
study!(CasesRequest, "cases", CasesReport, |r| r.run());
study!(FrfRequest, "frf", FrfReport, |r| Ok(r.run()?.report));
study!(FitRequest, "fit", FitReport, |r| Ok(r.run()?.report));

/// Calls the macro `$m` with the list of the studies' requests, `name => Type` each (the
/// registration of [`Study`]): `nmp::for_each_study!(my_macro)` expands to `my_macro! {
/// compare => nmp::study::request::CompareRequest, … }`.
#[macro_export]
macro_rules! for_each_study {
    ($m:ident) => {
        $m! {
            simulate => $crate::study::request::SimulateRequest,
            compare => $crate::study::request::CompareRequest,
            advise => $crate::study::request::AdviseRequest,
            sweep => $crate::study::request::SweepRequest,
            robust => $crate::study::request::RobustRequest,
            learn => $crate::study::learn::LearnRequest,
            mrff => $crate::study::MrffRequest,
            wave => $crate::study::WaveRequest,
            pneumatic => $crate::study::PneumaticRequest,
            tables => $crate::study::TablesRequest,
            cases => $crate::study::CasesRequest,
            frf => $crate::study::frf::FrfRequest,
            fit => $crate::study::fit::FitRequest,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::Study;

    /// Every registered study's name is its command's, and its default request serializes
    /// into a record of keys (what the Python package reads its keywords from).
    #[test]
    fn every_registered_study_has_its_name_and_a_record_of_keys() {
        macro_rules! check {
            ($($name:ident => $t:ty),* $(,)?) => {$(
                assert_eq!(<$t as Study>::NAME, stringify!($name));
                let v = serde_json::to_value(<$t>::default()).unwrap();
                assert!(v.is_object(), "{}", stringify!($name));
            )*};
        }
        crate::for_each_study!(check);
    }
}
