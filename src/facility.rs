//! The facility's physical data: containers and the layouts they form.
//! A leaf of the layer order (docs/architecture.md): the scenario, the
//! simulator and the collision model all read these types.

/// One container's physical data.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
