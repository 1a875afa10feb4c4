//! Studies: the experiments users run and the report shows, as typed requests whose run
//! returns a typed record that the CLI (and the Python package) render. The top layer: it may
//! use every other module, none uses it; it holds no algorithm, only the turning of a request
//! into calls of the layers below and a report.
//!
//! Every study with a JSON record implements [`Study`] ([`registry`]: its name, its record, its
//! run), and [`for_each_study!`](crate::for_each_study) lists them; the Python package offers
//! each one through one generic function over that list. A new study is one file (its request,
//! with every default in its `Default`, and its record) plus its registration in [`registry`].
//!
//! - [`request`]: the studies of the loop (`simulate`, `design`, `compare`, `advise`, `sweep`,
//!   `robust`, and `table_run` for a table given by file) and their records (the JSON
//!   contracts), over [`crate::sim::compare`], [`crate::sim::sweep`], [`crate::sim::advise`] (Chapter 9's
//!   decision guide) and [`crate::robust`];
//! - [`tables`](tables()): Tables 9.1-9.3 on one of our plants (`nmp tables`);
//! - [`cases`]: Section 2.5's eight zero placements with PPTC (`nmp cases`);
//! - [`learn`]: `nmp learn`, over [`crate::learn`] and [`crate::ff::table`];
//! - [`frf`] and [`fit`]: the requests and records of `nmp frf` and `nmp fit`, from a periodic
//!   measurement to its frequency response and a model; the estimation and the fit themselves
//!   are [`crate::ident`]'s;
//! - [`export`]: a design made ready for a C controller (`nmp export`);
//! - [`mrff`], [`wave`] and [`pneumatic`]: the realizations of the multirate feedforward and
//!   Table 6.1 (`nmp mrff`), the wave model of Chapter 8 with its filter and pressure loop (`nmp
//!   wave`), the pneumatic stage of Chapter 7 with its three configurations (`nmp pneumatic`),
//!   each with its record;
//! - [`report`]: the report's experiments chapter by chapter (`nmp reproduce`), and the page of
//!   a comparison (`nmp compare --report`), as tables and figure data, beside the
//!   dissertation's printed figures ([`crate::printed`]);
//! - [`contract`]: the problem settings the requests share (`contract::Limits`).

pub mod cases;
pub mod contract;
pub mod export;
pub mod fit;
pub mod frf;
pub mod learn;
pub mod mrff;
pub mod pneumatic;
pub mod registry;
pub mod report;
pub mod request;
pub mod tables;
pub mod wave;

pub use cases::{CaseRecord, CasesReport, CasesRequest};
pub use mrff::{MrffReport, MrffRequest, MrffStudy};
pub use pneumatic::{PneumaticReport, PneumaticRequest, PneumaticStudy};
pub use registry::Study;
pub use tables::{
    TableOutcome, TableRecord, TableRow, TableRun, Tables, TablesReport, TablesRequest, Tabulated,
    tables,
};
pub use wave::{WaveReport, WaveRequest, WaveStudy};
