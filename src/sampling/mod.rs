//! Node generation methods and the PRM driver of the paper's experiments.
//!
//! Five samplers, each a [`NodeSampler`] over any [`StateSpace`](crate::space::StateSpace)
//! that counts the collision checks it spends (the paper's #CD NodeGen) and clearance
//! queries apart, seeded with `ChaCha8Rng`, and giving up with [`SampleError::GaveUp`]
//! after a bounded number of attempts:
//!
//! | [`Method`] | type | paper |
//! |---|---|---|
//! | `basic` | [`BasicSampler`] | Kavraki, Svestka, Latombe, Overmars 1996 |
//! | `obprm` | [`ObstacleSampler`] | Amato, Bayazit, Dale, Jones, Vallejo 1998 |
//! | `gauss` | [`GaussianSampler`] | Boor, Overmars, van der Stappen 1999 |
//! | `bridge` | [`BridgeSampler`] | Hsu, Jiang, Reif, Sun 2003 |
//! | `maprm` | [`MedialAxisSampler`] | Wilmarth, Amato, Stiller 1999 |
//!
//! Each type's docs say where ours differs from its paper; `docs/samplers.md` has the
//! whole account.

mod basic;
mod bridge;
mod gauss;
mod maprm;
mod method;
mod obprm;
mod probe;
mod skeleton;

pub use basic::BasicSampler;
pub use bridge::BridgeSampler;
pub use gauss::GaussianSampler;
pub use maprm::MedialAxisSampler;
pub use method::{
    Method, NodeSampler, SampleCounts, SampleError, SamplerSettings, UnknownMethodError,
    sample_nodes,
};
pub use obprm::ObstacleSampler;
pub use prm::{Connect, ParseConnectError, Prm, PrmError, StepRecord, Stop};
pub use skeleton::Sampler;

mod neighbours;
mod prm;
