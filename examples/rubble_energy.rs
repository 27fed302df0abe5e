//! The kinetic energy of a saved state split into translation and rotation: is what is left
//! of a settling rubble's motion sliding or rocking?
//!
//!     cargo run --release --example rubble_energy -- validation/runs/full_detailed/rubble.json

use keelsim::checkpoint::SavedState;

fn main() -> Result<(), String> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: rubble_energy STATE (rubble.json or checkpoint.json)")?;
    let w = SavedState::load(std::path::Path::new(&path))?.restore()?;
    let b = &w.bodies;
    let total = w.kinetic_energy();
    let translation: f64 = (0..b.len())
        .map(|j| 0.5 * b.mass[j] * b.velocity[j].norm_squared())
        .sum();
    let rotation = total - translation;
    println!(
        "{path}: {} blocks, kinetic energy {total:.2} J: translation {translation:.2} J, rotation {rotation:.2} J ({:.0} %)",
        b.len(),
        100.0 * rotation / total
    );
    Ok(())
}
