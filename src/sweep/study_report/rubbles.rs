//! The rubbles of the study: how each formed, its keel, and what sets the porosity they span.

use super::{mean_pm, Manifest, Run};
use crate::figure::fixed;
use crate::stats::{mean_and_range, multiple_fit};
use crate::sweep::signed;
use crate::sweep::table2_report::plural;
use std::fmt::Write as _;

/// What the porosity paragraphs group and fit a rubble by.
struct Keel {
    porosity: f64,
    h_m: f64,
    homogeneous: bool,
    resettled: bool,
    release_speed: Option<f64>,
}

impl Keel {
    /// Mixed blocks punched as the generation saved them: the set in which only the seed, the
    /// keel depth and the release velocity change.
    fn mixed_as_formed(&self) -> bool {
        !self.homogeneous && !self.resettled
    }
}

/// The rubbles: how each formed and its keel, and the porosity they span.
pub(super) fn section(md: &mut String, m: &Manifest, base: &[&Run]) {
    let _ = writeln!(md, "## The rubbles\n");
    let _ = writeln!(
        md,
        "Each rubble's keel as its lowest-μ run punched it. \"re-settled\": formed at a larger μ \
         and formed again at the punch μ before it (`punch.settle_friction` or \
         `settle_at_lower_friction`); \"as formed\": punched as the generation saved it. Release \
         speed and spin: the largest random component of each block's velocity at release.\n"
    );
    let _ = writeln!(
        md,
        "| rubble | blocks | blocks are | formed | seed | release speed (m/s) | release spin (rad/s) | h (m) | h_δ0 (m) | η | μ run |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    let mut keels: Vec<Keel> = Vec::new();
    for r in &m.rubbles {
        let mut of: Vec<&&Run> = base.iter().filter(|x| x.rubble() == r.name).collect();
        of.sort_by(|a, b| a.mu().total_cmp(&b.mu()));
        let Some(first) = of.first() else { continue };
        let s = &first.common.summary;
        let formed = match (&s.settle, s.rubble_friction) {
            (Some(_), Some(mu)) => format!("re-settled at μ {}", first.mu().min(mu)),
            (Some(_), None) => "re-settled".into(),
            (None, Some(mu)) => format!("as formed at μ {mu}"),
            (None, None) => "as formed".into(),
        };
        let spec = first.spec.as_ref();
        let opt = |v: Option<String>| v.unwrap_or_else(|| "–".into());
        let _ = writeln!(
            md,
            "| {} | {} | {} | {formed} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {} |",
            r.name,
            s.blocks,
            if first.homogeneous() { "equal" } else { "mixed" },
            opt(spec.map(|g| g.seed.to_string())),
            opt(spec.map(|g| g.release_speed.to_string())),
            opt(spec.map(|g| g.release_spin.to_string())),
            s.h_m,
            s.h_delta0_m,
            s.porosity,
            of.iter().map(|x| x.mu().to_string()).collect::<Vec<_>>().join(", "),
        );
        keels.push(Keel {
            porosity: s.porosity,
            h_m: s.h_m,
            homogeneous: first.homogeneous(),
            resettled: s.settle.is_some(),
            release_speed: spec.map(|g| g.release_speed),
        });
    }
    if keels.is_empty() {
        let _ = writeln!(md, "\nNo run has finished yet.\n");
        return;
    }
    let eta: Vec<f64> = keels.iter().map(|k| k.porosity).collect();
    let (_, lo, hi) = mean_and_range(&eta);
    let group = |pick: &dyn Fn(&Keel) -> bool| -> String {
        let v: Vec<f64> = keels.iter().filter(|k| pick(k)).map(|k| k.porosity).collect();
        if v.is_empty() {
            "–".into()
        } else {
            format!("{} ({} rubble{})", mean_pm(&v, 3), v.len(), plural(v.len()))
        }
    };
    let _ = writeln!(
        md,
        "\nPorosity over the {} rubbles: {lo:.3} … {hi:.3}, mean {}. Mixed blocks {}, equal \
         blocks {}; re-settled {}, as formed {}.",
        keels.len(),
        mean_pm(&eta, 3),
        group(&|k| !k.homogeneous),
        group(&|k| k.homogeneous),
        group(&|k| k.resettled),
        group(&|k| !k.resettled),
    );
    let mut speeds: Vec<f64> = keels.iter().filter_map(|k| k.release_speed).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    if speeds.len() > 1 {
        let by_speed: Vec<String> = speeds
            .iter()
            .map(|&v| {
                format!(
                    "{v} m/s: {}",
                    group(&|k| k.mixed_as_formed() && k.release_speed == Some(v))
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "By release speed, mixed rubbles as formed: {}.",
            by_speed.join("; ")
        );
    }
    porosity_fit(md, &keels);
    let _ = writeln!(md);
}

/// What sets the porosity of the mixed rubbles punched as formed, where only the seed, the
/// keel depth and the release velocity change: the least-squares plane η = a + b h + c v
/// (h the keel depth, v the release speed; the spin rises with it), each coefficient with its
/// 95 % CI, and the change of η each brings over the span the rubbles cover.
fn porosity_fit(md: &mut String, keels: &[Keel]) {
    let set: Vec<(&Keel, f64)> = keels
        .iter()
        .filter(|k| k.mixed_as_formed())
        .filter_map(|k| Some((k, k.release_speed?)))
        .collect();
    let x: Vec<Vec<f64>> = set.iter().map(|(k, v)| vec![k.h_m, *v]).collect();
    let eta: Vec<f64> = set.iter().map(|(k, _)| k.porosity).collect();
    let Some(fit) = multiple_fit(&x, &eta) else { return };
    let span = |j: usize| {
        let (_, lo, hi) = mean_and_range(&x.iter().map(|r| r[j]).collect::<Vec<_>>());
        (lo, hi)
    };
    let effect = |j: usize, unit: &str, digits: usize| {
        let (b, ci) = (fit.coefficients[j + 1], fit.ci[j + 1]);
        let (lo, hi) = span(j);
        format!(
            "{} per {unit} (95 % CI {} … {}), {} over {lo:.digits$} … {hi:.digits$} {unit}",
            signed(b, 4),
            signed(b - ci, 4),
            signed(b + ci, 4),
            signed(b * (hi - lo), 4),
        )
    };
    let measurable = |j: usize| fit.coefficients[j + 1].abs() > fit.ci[j + 1];
    let verdict = match (measurable(0), measurable(1)) {
        (true, false) => "the keel depth sets the porosity here; the effect of the release velocity is not resolved against the scatter between seeds",
        (false, true) => "the release velocity sets the porosity here; the effect of the keel depth is not resolved against the scatter between seeds",
        (true, true) => "both the keel depth and the release velocity set the porosity here",
        (false, false) => "neither effect is resolved against the scatter between seeds",
    };
    let _ = writeln!(
        md,
        "Least-squares plane over the {} mixed rubbles punched as formed, η = {} + b h + c v \
         (h the keel depth, v the release speed, its spin rising with it): b = {}; c = {}. \
         A coefficient whose CI excludes zero is an effect: {verdict}.",
        fit.n,
        fixed(fit.coefficients[0], 3),
        effect(0, "m", 2),
        effect(1, "m/s", 1),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_porosity_plane_names_the_effect_its_interval_shows() {
        // η = 0.30 + 0.04 h with a ±0.002 wobble the release speed does not follow: the depth
        // is an effect, the speed is not; homogeneous and re-settled rubbles stay out.
        let keel = |h_m: f64, v: f64, wobble: f64| Keel {
            porosity: 0.30 + 0.04 * h_m + wobble,
            h_m,
            homogeneous: false,
            resettled: false,
            release_speed: Some(v),
        };
        let mut keels = vec![
            keel(1.5, 0.1, 0.002),
            keel(2.0, 0.2, -0.002),
            keel(2.5, 0.3, 0.002),
            keel(3.0, 0.1, -0.002),
            keel(3.5, 0.2, 0.002),
            keel(4.0, 0.3, -0.002),
        ];
        keels.push(Keel {
            homogeneous: true,
            ..keel(2.0, 0.2, 0.1)
        });
        keels.push(Keel {
            resettled: true,
            ..keel(2.0, 0.2, 0.1)
        });
        let mut md = String::new();
        porosity_fit(&mut md, &keels);
        assert!(md.contains("over the 6 mixed rubbles"), "{md}");
        assert!(
            md.contains("the keel depth sets the porosity here; the effect of the release velocity is not"),
            "{md}"
        );
        assert!(md.contains("over 1.50 … 4.00 m"), "{md}");
        // Too few rubbles for a degree of freedom: no paragraph.
        let mut md = String::new();
        porosity_fit(&mut md, &keels[..3]);
        assert!(md.is_empty());
    }
}
