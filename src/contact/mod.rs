//! Contact: Munjiza's penalty potential contact force between tetrahedral elements, with
//! damping, no tension and friction (method §2.2–2.4), between blocks and against the
//! analytic boundaries.
//!
//! Convention for the penalty s: keelsim evaluates **both roles** of every element pair
//! (each element once as contactor, once as target) and does not scale the sum, exactly as
//! written in method §2.3. Two flat faces pressed a depth d into each other then feel
//! F = 4 s d A (1/h_α + 1/h_β). A code that evaluates one role and doubles it uses an s
//! that differs from keelsim's by that factor.
//!
//! Only a block's boundary triangles are clipped ([`FaceSet::Boundary`]): faces shared by
//! two elements of the same block lie in the same target element with opposite normals and
//! cancel, which the test `internal_faces_cancel_exactly` checks against the full sum. The
//! contact law (damping, no tension, friction) is applied to each element pair, whose clipped
//! area Γ_o then counts only real block surface.
//!
//! Contact cache ([`PairCache`], [`block_pair_cached`]): in a rubble a pair's blocks move a few
//! µm per step relative to each other, so a full search of every face against every plane and
//! element of the other block finds the same few candidates step after step. A search
//! records, for each face, the planes and elements it can reach while every point of either
//! block moves by less than a skin relative to the other; until the blocks have moved that
//! far, only those are clipped. The rest provably adds nothing (each left-out test bounds a
//! linear function over a polygon by its vertices), and what is clipped is clipped in the
//! same order with the same arithmetic, so the wrench is bitwise the full search's.
//!
//! The face integrals go through a [`FaceKernel`]: [`potential::Exact`], the kernel of every
//! run, or [`reference::Reference`], the earlier evaluation of the same integrals that the
//! property test `tests/contact_reference.rs` holds it to.

pub mod bond;
pub mod bond_set;
pub mod boundary;
pub mod law;
pub mod pair;
pub mod potential;
pub mod reference;
pub mod refresh;

pub use boundary::{block_boundary, BoundaryWrench};
pub use law::{damping_and_friction, ContactLaw};
pub use pair::{
    block_pair, block_pair_cached, block_pair_cached_with, block_pair_with, BodyView, ElementContact, FaceKernel,
    FaceSet, PairCache, PairScratch, PairWrench,
};
