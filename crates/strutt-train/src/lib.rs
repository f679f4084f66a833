//! strutt-train — the exact linear engines of strutt on any gear train
//! ([`strutt_model::train::GearTrain`]): Floquet stability over the train's common period,
//! the periodic forced response with every mesh closed, pre-load sizing for any pre-load
//! pattern, and modal damping. Libraries return data; nothing here prints.
pub mod contact;
pub mod floquet;
pub mod forced;
pub mod preload;
