//! Contact: Munjiza's penalty potential contact force between tetrahedral elements, with
//! damping, no tension and friction (SPEC §2.2–2.4), between blocks and against the
//! analytic boundaries.
//!
//! Convention for the penalty s: keelsim evaluates **both roles** of every element pair
//! (each element once as contactor, once as target) and does not scale the sum, exactly as
//! written in SPEC §2.3. Two flat faces pressed a depth d into each other then feel
//! F = 4 s d A (1/h_α + 1/h_β). A code that evaluates one role and doubles it uses an s
//! that differs from keelsim's by that factor.
//!
//! Only a block's boundary triangles are clipped ([`FaceSet::Boundary`]): faces shared by
//! two elements of the same block lie in the same target element with opposite normals and
//! cancel, which the test `internal_faces_cancel_exactly` checks against the full sum. The
//! contact law (damping, no tension, friction) is applied to each element pair, whose clipped
//! area Γ_o then counts only real block surface.

pub mod boundary;
pub mod law;
pub mod pair;
pub mod potential;

pub use boundary::{block_boundary, BoundaryWrench};
pub use law::{damping_and_friction, ContactLaw};
pub use pair::{block_pair, block_pair_cached, BodyView, FaceCandidate, FaceSet, PairCache, PairScratch, PairWrench};
