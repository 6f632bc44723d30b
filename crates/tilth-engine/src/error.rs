//! Engine errors. Messages say what is wrong and how to fix it.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum EngineError {
    #[error("no contact model for materials '{0}' and '{1}': add a [[contact]] entry with materials = [\"{0}\", \"{1}\"] (pair properties are never combined from per-body values)")]
    MissingContactModel(String, String),
    #[error("invalid world: {0}")]
    Invalid(String),
    #[error("{0}")]
    BlowUp(Box<crate::guard::BlowUpReport>),
    /// A capsule (residue piece) blew up; the report says which and why.
    #[error("{0}")]
    CapsuleBlowUp(Box<crate::guard::CapsuleBlowUpReport>),
}
