//! The facility's physical data: containers and the layouts they form.
//! A leaf of the layer order (docs/architecture.md): the scenario, the
//! simulator and the collision model all read these types.

/// One container's physical data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContainerSpec {
    pub name: String,
    pub capacity: f64,
    /// Fill drift, volume per second.
    pub mu: f64,
    /// Fill noise, volume per sqrt(second).
    pub sigma: f64,
    pub bale_size: f64,
    /// Press seconds per bale.
    pub press_slope: f64,
    /// Press seconds per emptying, whatever the volume.
    pub press_offset: f64,
    /// Higher ideal emptying volume.
    pub hi: f64,
    /// Lower ideal emptying volume.
    pub lo: f64,
}

impl ContainerSpec {
    /// Seconds the press is busy after emptying volume `e`: `o + s·e/b`.
    pub fn press_time(&self, e: f64) -> f64 {
        self.press_offset + self.press_slope * e / self.bale_size
    }
}

/// A set of containers that share `presses` identical presses.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub name: String,
    pub containers: Vec<ContainerSpec>,
    /// At least 1 (docs/model.md, "Several presses").
    pub presses: usize,
    /// The longest press time of any container emptied at capacity; the
    /// observation divides the press timer by it.
    pub max_press_time: f64,
}

impl Layout {
    /// A layout with one press; [`Layout::with_presses`] gives it more.
    pub fn new(name: String, containers: Vec<ContainerSpec>) -> Self {
        let max_press_time = containers
            .iter()
            .map(|k| k.press_time(k.capacity))
            .fold(f64::MIN_POSITIVE, f64::max);
        Self {
            name,
            containers,
            presses: 1,
            max_press_time,
        }
    }

    pub fn with_presses(mut self, presses: usize) -> Self {
        assert!(presses >= 1, "a layout has at least one press");
        self.presses = presses;
        self
    }

    pub fn len(&self) -> usize {
        self.containers.len()
    }

    pub fn is_empty(&self) -> bool {
        self.containers.is_empty()
    }

    /// Length of the observation vector the networks see.
    pub fn observation_size(&self) -> usize {
        3 * self.len() + self.presses
    }
}

/// The facility a model was made for: the layout's containers with every
/// parameter, its presses and the decision step. Trained policies and
/// collision models record it, and every command that loads one refuses it
/// on a facility that differs, whatever its folder or layout is called
/// (docs/models.md, "Models belong to their facility").
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FacilityRecord {
    /// The layout's name when the model was made; not compared, so a model
    /// serves a layout of the same containers under another name.
    pub layout: String,
    pub presses: usize,
    /// Seconds per decision step.
    pub dt_s: f64,
    pub containers: Vec<ContainerSpec>,
}

/// What [`FacilityRecord::refusal`] refuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    Policy,
    CollisionModel,
}

impl FacilityRecord {
    pub fn new(layout: &Layout, dt_s: f64) -> Self {
        Self {
            layout: layout.name.clone(),
            presses: layout.presses,
            dt_s,
            containers: layout.containers.clone(),
        }
    }

    /// Why a `kind` of model that recorded `recorded` may not run
    /// `wanted`, or `None` when it may: policies and collision models are
    /// refused in the same words.
    pub fn refusal(recorded: Option<&Self>, wanted: &Self, kind: ModelKind) -> Option<String> {
        let (made, made_for, recordable) = match kind {
            ModelKind::Policy => ("trained", "trained on", "seeds trained with its settings"),
            ModelKind::CollisionModel => ("made", "made for", "a model of its layout"),
        };
        let Some(own) = recorded else {
            return Some(format!(
                "it records no facility ({made} before models recorded theirs: `bunkerlab models --record-facility` records the scenario's in {recordable})"
            ));
        };
        let differences = own.differences(wanted);
        (!differences.is_empty()).then(|| {
            format!(
                "it was {made_for} another facility than layout `{}`: {}",
                wanted.layout,
                differences.join("; ")
            )
        })
    }

    /// How this record (a model's) differs from `wanted` (the facility it
    /// is asked to run), one phrase per difference, at most a few
    /// containers named; empty when the model fits.
    pub fn differences(&self, wanted: &Self) -> Vec<String> {
        let mut found = Vec::new();
        if self.presses != wanted.presses {
            found.push(format!(
                "{} press(es), not {}",
                self.presses, wanted.presses
            ));
        }
        if self.dt_s != wanted.dt_s {
            found.push(format!("a step of {} s, not {} s", self.dt_s, wanted.dt_s));
        }
        if self.containers.len() != wanted.containers.len() {
            found.push(format!(
                "{} containers, not {}",
                self.containers.len(),
                wanted.containers.len()
            ));
            return found;
        }
        const SHOWN: usize = 3;
        let unequal: Vec<String> = self
            .containers
            .iter()
            .zip(&wanted.containers)
            .filter_map(|(had, want)| container_difference(had, want))
            .collect();
        let hidden = unequal.len().saturating_sub(SHOWN);
        found.extend(unequal.into_iter().take(SHOWN));
        if hidden > 0 {
            found.push(format!("and {hidden} more container(s) differ"));
        }
        found
    }
}

/// The first parameter in which container `had` (a model's) differs from
/// `want`, worded; `None` when they are the same.
fn container_difference(had: &ContainerSpec, want: &ContainerSpec) -> Option<String> {
    if had.name != want.name {
        return Some(format!("container {} where {} is", had.name, want.name));
    }
    let parameters = [
        ("capacity", had.capacity, want.capacity),
        ("fill_mu", had.mu, want.mu),
        ("fill_sigma", had.sigma, want.sigma),
        ("bale_size", had.bale_size, want.bale_size),
        ("press_slope_s", had.press_slope, want.press_slope),
        ("press_offset_s", had.press_offset, want.press_offset),
        ("higher peak", had.hi, want.hi),
        ("lower peak", had.lo, want.lo),
    ];
    parameters
        .iter()
        .find(|(_, a, b)| a != b)
        .map(|(key, a, b)| format!("container {} has {key} {a}, not {b}", had.name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn container(name: &str, mu: f64) -> ContainerSpec {
        ContainerSpec {
            name: name.into(),
            capacity: 40.0,
            mu,
            sigma: 0.02,
            bale_size: 10.0,
            press_slope: 200.0,
            press_offset: 100.0,
            hi: 26.0,
            lo: 14.0,
        }
    }

    fn record(containers: Vec<ContainerSpec>, presses: usize, dt: f64) -> FacilityRecord {
        FacilityRecord::new(
            &Layout::new("2b1p".into(), containers).with_presses(presses),
            dt,
        )
    }

    #[test]
    fn a_record_names_what_differs_and_ignores_the_layout_name() {
        let plant = record(vec![container("A", 0.003), container("B", 0.002)], 1, 60.0);
        let renamed = FacilityRecord {
            layout: "mine".into(),
            ..plant.clone()
        };
        assert!(renamed.differences(&plant).is_empty());

        let other = record(vec![container("A", 0.004), container("C", 0.002)], 2, 30.0);
        assert_eq!(
            other.differences(&plant),
            [
                "2 press(es), not 1",
                "a step of 30 s, not 60 s",
                "container A has fill_mu 0.004, not 0.003",
                "container C where B is",
            ]
        );
        let shorter = record(vec![container("A", 0.003)], 1, 60.0);
        assert_eq!(shorter.differences(&plant), ["1 containers, not 2"]);
        let many: Vec<ContainerSpec> = (0..5).map(|i| container(&i.to_string(), 0.1)).collect();
        let fewer: Vec<ContainerSpec> = (0..5).map(|i| container(&i.to_string(), 0.2)).collect();
        let found = record(many, 1, 60.0).differences(&record(fewer, 1, 60.0));
        assert_eq!(found.len(), 4);
        assert_eq!(found[3], "and 2 more container(s) differ");
    }
}
