//! Learning to plan: the paper's PPO with the physics-aware action mask.
//!
//! - [`nn`] — dense and convolution layers, tanh, Adam (sgemm through
//!   `matrixmultiply`; runs on wasm32 too, so a trained policy deploys in the
//!   page).
//! - [`crop`] — the paper network's workspace cropped to the target's box
//!   (per-shape training that scales with the target), and back.
//! - [`features`] — workspace-independent features of a candidate action.
//! - [`imitate`] — warm start by imitating the search planner's plans
//!   (cross-entropy over the mask's candidates) before PPO.
//! - [`network`] — what PPO asks of a network ([`network::Network`]), the
//!   generalist network (one policy for any shape) and [`network::Policy`],
//!   either network as a policy file holds it.
//! - [`policy`] — the paper's network over the built and target voxels, the
//!   masked softmax, sampling and greedy (maximum-likelihood) choice.
//! - [`ppo`] — the rollout buffer, GAE, and the clipped-surrogate update with
//!   value loss and entropy bonus; [`ppo::PpoConfig`] holds the paper's
//!   hyper-parameters.
//! - [`rollout`] — an environment the policy steps (masked, or vanilla RL
//!   with its terminal penalty), S memoised across episodes, and deployment
//!   (by maximum likelihood, then sampled rollouts).
//!
//! Data enters as observations and valid-action lists that the caller builds
//! from a [`crate::env::BuildState`] and a mask; it leaves as updated weights.
//! The network sits behind plain forward/backward calls, so another backend
//! (a GPU one) can stand in for [`nn`] without touching [`ppo`].

pub mod crop;
pub mod features;
pub mod imitate;
pub mod network;
pub mod nn;
pub mod paper_net;
pub mod ppo;
pub mod rollout;
