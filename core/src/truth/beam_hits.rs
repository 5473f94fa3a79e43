//! The true hit point of every beam of one scan, on `/truth/hits`.

/// The true world-frame hit point of each beam of the `/scan` message with the same
/// `stamp_ns`, in beam order. A beam that hit nothing within the lidar's reach has
/// `[NaN; 3]`. The hit is where the *true* ray (with the injected mount error) met the
/// scene, before range noise and quantisation.
///
/// Wire format (`scantwin_msgs/msg/BeamHits`, CDR):
/// ```text
/// builtin_interfaces/Time stamp   # = the scan's stamp
/// float64[] x_m                   # one per beam, NaN for no hit
/// float64[] y_m
/// float64[] z_m
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BeamHits {
    /// Stamp of the scan these hits belong to, ns.
    pub stamp_ns: i64,
    /// Hit points in the world frame, m.
    pub hits_m: Vec<[f64; 3]>,
}

impl BeamHits {
    /// Whether beam `i` hit something.
    pub fn is_hit(&self, i: usize) -> bool {
        self.hits_m.get(i).is_some_and(|h| h[0].is_finite())
    }
}
