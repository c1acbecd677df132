//! Figures from run logs, drawn with plotters as SVG or PNG (`palpate figure`).
//!
//! The step figures are built from [`crate::metrics`] alone ([`StepTable`](crate::metrics::StepTable)
//! and [`BoxStats`](crate::metrics::BoxStats)): this module computes no statistic of its
//! own, so a figure and the numbers of `palpate summary` / `palpate export` cannot
//! disagree. It must not run simulations nor change logs; it reads logs only through
//! [`figures::load_runs`].
//!
//! Files, one concept each:
//! - [`figure`](mod@figure): [`Figure`] and its [`Panel`]s, rendered to SVG or PNG, the one
//!   type every figure builder produces;
//! - [`figures`]: the paper's figures (fig5, fig9, fig13) and a run's timeline, with the
//!   checks of their inputs, and [`make_figure`], from logs to a file;
//! - [`cloud_figures`]: the tactile cloud's figures (coverage over time, fig11, fig4),
//!   built from [`crate::recon`] (the only figures not built from the step table);
//! - [`fig18`](mod@fig18): Exp 4's contacts per object configuration and controller, from
//!   the step table at the end of every measured grasp;
//! - [`link_contact`](mod@link_contact): an experiment's fraction of steps in contact per
//!   link, grouped by finger, one bar per controller;
//! - [`bars`]: a panel of grouped bars (categories in bands on x, a series per colour);
//! - [`scatter`]: a panel of a point cloud projected on two axes, coloured by a value;
//! - [`boxplot`]: a panel of box plots (groups on x, a series per colour, a reference line);
//! - [`timeline`](mod@timeline): a panel of series over time;
//! - [`style`]: the embedded font, the palette and text sizes;
//! - [`error`] holds [`PlotError`].
pub mod bars;
pub mod boxplot;
pub mod cloud_figures;
pub mod error;
pub mod fig18;
pub mod figure;
pub mod figures;
pub mod link_contact;
pub mod scatter;
pub mod style;
pub mod timeline;

pub use bars::{Band, BarChart};
pub use boxplot::{BoxGroup, BoxPlotChart, ReferenceLine};
pub use error::{DrawError, PlotError, PlotResult};
pub use figure::{method_name, Figure, ImageFormat, Panel};
pub use figures::{build, fig13, fig5, fig9, load_runs, make_figure, timeline, FigureKind};
pub use link_contact::{link_contact_figure, LinkContactGroup};
pub use scatter::ScatterChart;
pub use timeline::{TimeSeries, TimelineChart};
