//! Shaft-order amplitudes of the window's signals (docs/model.md §10c): one DFT bin per order,
//! streamed over the window like the measures of section 10.
//!
//! On the periodic orbit the window holds whole periods, so shaft order k (k·q a whole number,
//! q the revolutions per period) completes a whole number of cycles in it: the single bin
//!
//!   X_k = (1/N)·Σ s(t_j)·e^(−i·k·Ω·t_j),   amplitude A_k = 2·|X_k|,   phase φ_k = arg X_k,
//!
//! is exact, without leakage, for s(t) = Σ A_k·cos(k·Ω·t + φ_k). t_j is the sample's time from
//! the window's start; the phasor e^(i·k·Ω·t_j) advances by one rotation e^(i·k·Ω·dt) per step,
//! the rotation computed once per point with libm on both paths, so the scalar and the batch
//! paths agree as closely as their signals do (1e-9, the batch's sine and cosine kernels).

use crate::driveline::{idx, Aux, Derived, State, N_DOF};
use crate::real::Real;

/// Most orders one run measures.
pub const MAX_ORDERS: usize = 12;

/// Highest shaft order accepted as a number (the mesh order N1 is at most 1000; `2mesh`
/// doubles it).
pub const MAX_ORDER: f64 = 5000.0;

/// Lowest shaft order accepted as a number: a thousandth of the shaft speed, the finest step
/// an order may be written in (three decimals), so that every column name stays short.
pub const MIN_ORDER: f64 = 0.001;

/// Largest m of `<m>mesh`.
pub const MAX_MESH_MULTIPLE: u32 = 100;

/// What an order may be written as, for messages.
pub const ORDER_GRAMMAR: &str = "an order is a number from 0.001 to 5000 with at most three \
     decimals (a multiple of the shaft speed, e.g. 2 or 1.5), `fluct` (the motor ripple's order \
     fluct_order), `mesh` (the mesh order pinion_teeth) or `<m>mesh` with m a whole number from \
     2 to 100 (e.g. `2mesh`)";

/// A signal whose orders are measured: its column prefix, its unit and the unit's column
/// suffix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    /// Column prefix, e.g. `support_accel_y`.
    pub name: &'static str,
    /// Unit, e.g. `m/s²`.
    pub unit: &'static str,
    /// The unit as a column suffix, e.g. `ms2`.
    pub suffix: &'static str,
    /// What the signal is, for people.
    pub what: &'static str,
}

/// Number of signals in [`SIGNALS`].
pub const N_SIGNALS: usize = 7;

/// The signals whose order amplitudes are measured, in column order.
pub const SIGNALS: [Signal; N_SIGNALS] = [
    Signal {
        name: "support_accel_y",
        unit: "m/s²",
        suffix: "ms2",
        what: "intermediate support acceleration ym'' (horizontal)",
    },
    Signal {
        name: "support_accel_z",
        unit: "m/s²",
        suffix: "ms2",
        what: "intermediate support acceleration zm'' (vertical)",
    },
    Signal {
        name: "pinion_torsion",
        unit: "°",
        suffix: "deg",
        what: "pinion torsion θP − Ω·t",
    },
    Signal {
        name: "mesh_force",
        unit: "N",
        suffix: "n",
        what: "dynamic mesh force F_n",
    },
    Signal {
        name: "dte",
        unit: "m",
        suffix: "m",
        what: "dynamic transmission error x_n",
    },
    Signal {
        name: "pinion_y",
        unit: "m",
        suffix: "m",
        what: "pinion lateral translation yP",
    },
    Signal {
        name: "pinion_z",
        unit: "m",
        suffix: "m",
        what: "pinion tangential translation zP",
    },
];

/// Index of the signal called `name` in [`SIGNALS`].
pub fn signal_index(name: &str) -> Option<usize> {
    SIGNALS.iter().position(|s| s.name == name)
}

/// One shaft order, as a user names it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// A fixed order of the shaft speed, e.g. 2 (the Cardan joints' order) \[-\].
    Shaft(f64),
    /// The motor ripple's order n_e (`fluct_order`): `fluct`.
    Fluct,
    /// m times the mesh order N1 (`pinion_teeth`): `mesh` (m = 1), `2mesh`, …
    Mesh(u32),
}

impl Order {
    /// Parses `2`, `1.5`, `fluct`, `mesh`, `2mesh`; an error says what is allowed
    /// ([`ORDER_GRAMMAR`]): a number in [[`MIN_ORDER`], [`MAX_ORDER`]] with at most three
    /// decimals, `fluct`, `mesh`, or `<m>mesh` with m a whole number 2…100 written without
    /// sign or leading zero (`mesh` itself is `1mesh`'s only spelling, so each order has one
    /// name and one column).
    pub fn parse(text: &str) -> Result<Order, String> {
        let t = text.trim();
        let refuse = |why: &str| Err(format!("`{t}` is not an order{why}: {ORDER_GRAMMAR}"));
        if t == "fluct" {
            return Ok(Order::Fluct);
        }
        if let Some(m) = t.strip_suffix("mesh") {
            if m.is_empty() {
                return Ok(Order::Mesh(1));
            }
            if m == "1" {
                return refuse(" (write `mesh`)");
            }
            let plain = m.bytes().all(|b| b.is_ascii_digit()) && !m.starts_with('0');
            return match m.parse::<u32>() {
                Ok(m) if plain && (2..=MAX_MESH_MULTIPLE).contains(&m) => Ok(Order::Mesh(m)),
                _ => refuse(""),
            };
        }
        match t.parse::<f64>() {
            Ok(k) if !(MIN_ORDER..=MAX_ORDER).contains(&k) => refuse(" (outside its range)"),
            Ok(k) if (k * 1000.0).round() / 1000.0 != k => refuse(" (more than three decimals)"),
            Ok(k) => Ok(Order::Shaft(k)),
            Err(_) => refuse(""),
        }
    }

    /// The order's name in column names: `2`, `1p5` (decimal point as `p`), `fluct`, `mesh`,
    /// `2mesh`.
    pub fn token(&self) -> String {
        match *self {
            Order::Shaft(k) => format!("{k}").replace('.', "p"),
            Order::Fluct => "fluct".into(),
            Order::Mesh(1) => "mesh".into(),
            Order::Mesh(m) => format!("{m}mesh"),
        }
    }

    /// The order as a user writes it: `2`, `1.5`, `fluct`, `mesh`, `2mesh`.
    pub fn text(&self) -> String {
        match *self {
            Order::Shaft(k) => format!("{k}"),
            _ => self.token(),
        }
    }

    /// The order as a multiple of the shaft speed, for the ripple order n_e and the mesh order
    /// N1 given \[-\].
    pub fn value_of(&self, fluct_order: f64, pinion_teeth: f64) -> f64 {
        match *self {
            Order::Shaft(k) => k,
            Order::Fluct => fluct_order,
            Order::Mesh(m) => f64::from(m) * pinion_teeth,
        }
    }

    /// The order of a parameter set's derived constants \[-\].
    pub fn value(&self, d: &Derived<f64>) -> f64 {
        self.value_of(d.fluct_order, d.n1)
    }
}

/// The orders a run measures: at most [`MAX_ORDERS`], no two with the same token.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderList {
    /// The orders in `..n`; the rest are unused (order 0).
    slots: [Order; MAX_ORDERS],
    n: usize,
}

impl Default for OrderList {
    /// Orders 1, 2 and 4, the ripple order, the mesh order and twice the mesh order.
    fn default() -> Self {
        Self::new(&[
            Order::Shaft(1.0),
            Order::Shaft(2.0),
            Order::Shaft(4.0),
            Order::Fluct,
            Order::Mesh(1),
            Order::Mesh(2),
        ])
        .expect("the default orders are distinct")
    }
}

impl OrderList {
    /// The list of `orders`; an error when one repeats another's token or there are more than
    /// [`MAX_ORDERS`].
    pub fn new(orders: &[Order]) -> Result<Self, String> {
        if orders.len() > MAX_ORDERS {
            return Err(format!(
                "{} orders given; at most {MAX_ORDERS} are measured",
                orders.len()
            ));
        }
        for (i, o) in orders.iter().enumerate() {
            if orders[..i].iter().any(|p| p.token() == o.token()) {
                return Err(format!("order `{}` is listed twice", o.text()));
            }
        }
        let mut slots = [Order::Shaft(0.0); MAX_ORDERS];
        slots[..orders.len()].copy_from_slice(orders);
        Ok(Self {
            slots,
            n: orders.len(),
        })
    }

    /// Parses each text with [`Order::parse`], then [`OrderList::new`].
    pub fn parse<S: AsRef<str>>(texts: &[S]) -> Result<Self, String> {
        let orders = texts
            .iter()
            .map(|t| Order::parse(t.as_ref()))
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(&orders)
    }

    /// The default orders for a case whose ripple order is `fluct_order`: [`OrderList::default`],
    /// without `fluct` when `fluct_order` is 0 (no ripple, so no ripple order to measure).
    pub fn default_for(fluct_order: f64) -> Self {
        let mut list = Self::default();
        if fluct_order == 0.0 {
            let kept: Vec<Order> = list
                .orders()
                .iter()
                .copied()
                .filter(|o| *o != Order::Fluct)
                .collect();
            list = Self::new(&kept).expect("a part of the default orders");
        }
        list
    }

    /// The orders of a case whose ripple order is `fluct_order`: `given` (the orders a user
    /// listed), checked, or [`OrderList::default_for`] when none were listed. An error when
    /// `given` lists `fluct` and `fluct_order` is 0: that names order 0, which no order may be.
    pub fn for_case(given: Option<Self>, fluct_order: f64) -> Result<Self, String> {
        match given {
            None => Ok(Self::default_for(fluct_order)),
            Some(list) if fluct_order == 0.0 && list.orders().contains(&Order::Fluct) => Err(
                "order `fluct` is the motor ripple's order fluct_order, which is 0 here (no \
                 ripple); leave `fluct` out of the orders, or give fluct_order above 0"
                    .to_string(),
            ),
            Some(list) => Ok(list),
        }
    }

    /// No orders at all (nothing measured, no columns).
    pub fn none() -> Self {
        Self::new(&[]).expect("empty")
    }

    /// The orders, in column order.
    pub fn orders(&self) -> &[Order] {
        &self.slots[..self.n]
    }

    /// Number of orders.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no order is measured.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The order columns: `(name, unit, signal index, order index)`, signal by signal, e.g.
    /// `support_accel_y_o2_ms2` (name `<signal>_o<token>_<unit suffix>`).
    pub fn columns(&self) -> Vec<(String, &'static str, usize, usize)> {
        let mut out = Vec::with_capacity(N_SIGNALS * self.len());
        for (s, sig) in SIGNALS.iter().enumerate() {
            for (j, o) in self.orders().iter().enumerate() {
                out.push((column_name(sig, o), sig.unit, s, j));
            }
        }
        out
    }

    /// The phasor rotation of each order over one step `dt_s` \[s\] for the set `d`.
    pub fn rotation(&self, d: &Derived<f64>, dt_s: f64) -> Rotation<f64> {
        let mut r = Rotation {
            cos: [1.0; MAX_ORDERS],
            sin: [0.0; MAX_ORDERS],
            n: self.len(),
        };
        for (j, o) in self.orders().iter().enumerate() {
            let (s, c) = (o.value(d) * d.omega * dt_s).sin_cos();
            r.cos[j] = c;
            r.sin[j] = s;
        }
        r
    }
}

/// The column of signal `sig` at order `o`: `<signal>_o<token>_<unit suffix>`.
pub fn column_name(sig: &Signal, o: &Order) -> String {
    format!("{}_o{}_{}", sig.name, o.token(), sig.suffix)
}

/// e^(i·k·Ω·dt) of each order, lane by lane; orders `n..` are unused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation<T> {
    /// cos(k·Ω·dt).
    pub cos: [T; MAX_ORDERS],
    /// sin(k·Ω·dt).
    pub sin: [T; MAX_ORDERS],
    /// Orders in use.
    pub n: usize,
}

/// The order amplitudes and phases of one run's window, for the orders of its [`OrderList`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrderAmplitudes {
    /// Orders measured.
    pub n: usize,
    /// `amplitude[s][j]`: amplitude A of signal `s` ([`SIGNALS`]) at order `j`, in the signal's
    /// unit.
    pub amplitude: [[f64; MAX_ORDERS]; N_SIGNALS],
    /// `phase_deg[s][j]`: phase φ of A·cos(k·Ω·t + φ), t from the window's start \[°\].
    pub phase_deg: [[f64; MAX_ORDERS]; N_SIGNALS],
}

impl OrderAmplitudes {
    /// The amplitudes in the order of [`OrderList::columns`].
    pub fn values(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(N_SIGNALS * self.n);
        for row in &self.amplitude {
            v.extend_from_slice(&row[..self.n]);
        }
        v
    }

    /// Whether every amplitude is finite.
    pub fn is_finite(&self) -> bool {
        self.amplitude
            .iter()
            .all(|row| row[..self.n].iter().all(|v| v.is_finite()))
    }
}

/// Accumulates Σ s·cos(k·Ω·t) and Σ s·sin(k·Ω·t) of every signal and order over the window.
#[derive(Debug, Clone, Copy)]
pub struct OrderAccumulator<T> {
    cos: [T; MAX_ORDERS],
    sin: [T; MAX_ORDERS],
    re: [[T; MAX_ORDERS]; N_SIGNALS],
    im: [[T; MAX_ORDERS]; N_SIGNALS],
    samples: T,
}

impl<T: Real> Default for OrderAccumulator<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> OrderAccumulator<T> {
    /// An empty accumulator, its phasors at 1 (t = 0 at the first sample).
    pub fn new() -> Self {
        let zero = T::splat(0.0);
        Self {
            cos: [T::splat(1.0); MAX_ORDERS],
            sin: [zero; MAX_ORDERS],
            re: [[zero; MAX_ORDERS]; N_SIGNALS],
            im: [[zero; MAX_ORDERS]; N_SIGNALS],
            samples: zero,
        }
    }

    /// Starts the lanes outside `keep` afresh, leaving the lanes in `keep`.
    #[inline(always)]
    pub fn reset_lanes(&mut self, keep: T::Mask) {
        let fresh = Self::new();
        let pick = |a: &mut T, b: T| *a = T::select(keep, *a, b);
        for j in 0..MAX_ORDERS {
            pick(&mut self.cos[j], fresh.cos[j]);
            pick(&mut self.sin[j], fresh.sin[j]);
            for s in 0..N_SIGNALS {
                pick(&mut self.re[s][j], fresh.re[s][j]);
                pick(&mut self.im[s][j], fresh.im[s][j]);
            }
        }
        pick(&mut self.samples, fresh.samples);
    }

    /// Adds one sample of every signal, in the order of [`SIGNALS`], then advances the phasors
    /// by `rot`.
    #[inline(always)]
    pub fn add_values(&mut self, rot: &Rotation<T>, values: &[T; N_SIGNALS]) {
        for j in 0..rot.n {
            let (c, s) = (self.cos[j], self.sin[j]);
            for (k, v) in values.iter().enumerate() {
                self.re[k][j] = v.mul_add(c, self.re[k][j]);
                self.im[k][j] = v.mul_add(s, self.im[k][j]);
            }
            self.cos[j] = c.mul_add(rot.cos[j], -(s * rot.sin[j]));
            self.sin[j] = s.mul_add(rot.cos[j], c * rot.sin[j]);
        }
        self.samples += T::splat(1.0);
    }

    /// Adds the sample at time `t` \[s\] from the window's start (state `y`, derivative `dy`,
    /// mesh quantities `aux`, all at (t, y)); `omega` is Ω \[rad/s\].
    #[inline(always)]
    pub fn add(
        &mut self,
        rot: &Rotation<T>,
        t: T,
        y: &State<T>,
        dy: &State<T>,
        aux: &Aux<T>,
        omega: T,
    ) {
        use idx::*;
        if rot.n == 0 {
            return;
        }
        let values = [
            dy[YM + N_DOF],
            dy[ZM + N_DOF],
            y[THETA_P] - omega * t,
            aux.mesh_force,
            aux.mesh_disp,
            y[YP],
            y[ZP],
        ];
        self.add_values(rot, &values);
    }

    /// The amplitudes and phases, lane by lane: `lane(v)` turns an accumulated value into the
    /// `f64` of the lane wanted (the identity for scalars). `n` orders are read.
    pub fn finish_with(&self, n: usize, lane: impl Fn(T) -> f64) -> OrderAmplitudes {
        let count = lane(self.samples).max(1.0);
        let mut out = OrderAmplitudes {
            n,
            amplitude: [[0.0; MAX_ORDERS]; N_SIGNALS],
            phase_deg: [[0.0; MAX_ORDERS]; N_SIGNALS],
        };
        for s in 0..N_SIGNALS {
            // the torsion is accumulated in radians and reported in degrees
            let scale = if SIGNALS[s].unit == "°" {
                180.0 / std::f64::consts::PI
            } else {
                1.0
            };
            for j in 0..n {
                let (re, im) = (lane(self.re[s][j]), lane(self.im[s][j]));
                out.amplitude[s][j] = 2.0 * re.hypot(im) / count * scale;
                out.phase_deg[s][j] = (-im).atan2(re).to_degrees();
            }
        }
        out
    }
}

impl OrderAccumulator<f64> {
    /// The amplitudes and phases of a scalar run.
    pub fn finish(&self, n: usize) -> OrderAmplitudes {
        self.finish_with(n, |v| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_parse_and_name_their_columns() {
        let list = OrderList::parse(&["1", "2.5", "fluct", "mesh", "2mesh"]).unwrap();
        let tokens: Vec<String> = list.orders().iter().map(Order::token).collect();
        assert_eq!(tokens, ["1", "2p5", "fluct", "mesh", "2mesh"]);
        let cols = list.columns();
        assert_eq!(cols.len(), N_SIGNALS * 5);
        assert_eq!(cols[1].0, "support_accel_y_o2p5_ms2");
        assert_eq!(cols[3 * 5 + 3].0, "mesh_force_omesh_n");
        assert_eq!(cols[2 * 5].0, "pinion_torsion_o1_deg");
        for bad in [
            "0", "-1", "nan", "inf", "1e9", "0mesh", "101mesh", "xmesh", "", "two",
        ] {
            assert!(Order::parse(bad).is_err(), "{bad:?}");
        }
        assert!(OrderList::parse(&["2", "2.0"]).is_err(), "a repeated order");
        let many: Vec<String> = (1..=13).map(|k| k.to_string()).collect();
        assert!(OrderList::parse(&many).is_err());
        assert_eq!(Order::Mesh(2).value_of(2.0, 10.0), 20.0);
        assert_eq!(Order::Fluct.value_of(1.5, 10.0), 1.5);
    }

    /// One grammar, whose message states its limits: a column name stays short, and every
    /// order has one spelling.
    #[test]
    fn the_order_grammar_holds_its_stated_limits() {
        for bad in [
            "5e-324", "0.0001", "0.0005", "5000.5", "1.2345", "1mesh", "01mesh", "+2mesh",
            "2 mesh", "-2mesh", "1e300",
        ] {
            let e = Order::parse(bad).unwrap_err();
            assert!(e.ends_with(ORDER_GRAMMAR), "{bad}: {e}");
            assert!(e.len() < ORDER_GRAMMAR.len() + 60, "{bad}: {e}");
        }
        assert!(Order::parse("1mesh").unwrap_err().contains("write `mesh`"));
        for (good, token) in [
            ("0.001", "0p001"),
            ("5000", "5000"),
            ("1.234", "1p234"),
            ("2e0", "2"),
            ("100mesh", "100mesh"),
            ("2mesh", "2mesh"),
        ] {
            assert_eq!(Order::parse(good).unwrap().token(), token, "{good}");
        }
        // the longest column name any order can make
        let longest = OrderList::parse(&["4999.999"]).unwrap().columns();
        assert!(longest.iter().all(|c| c.0.len() <= 32), "{longest:?}");
    }

    /// `fluct` is the ripple order: with no ripple (fluct_order 0) it would be order 0, which
    /// no order may be; the default orders then leave it out.
    #[test]
    fn fluct_needs_a_ripple() {
        let given = OrderList::parse(&["2", "fluct"]).unwrap();
        assert!(OrderList::for_case(Some(given), 0.0)
            .unwrap_err()
            .contains("fluct_order"));
        assert_eq!(OrderList::for_case(Some(given), 2.0).unwrap(), given);
        let none = OrderList::for_case(None, 0.0).unwrap();
        assert!(!none.orders().contains(&Order::Fluct));
        assert_eq!(none.len(), OrderList::default().len() - 1);
        assert_eq!(
            OrderList::for_case(None, 2.0).unwrap(),
            OrderList::default()
        );
    }

    /// A signal built from known tones: every order's amplitude and phase come out exact, and
    /// orders absent from the signal come out zero.
    #[test]
    fn known_tones_come_out_exact() {
        let omega = 157.0796;
        let q = 2.0; // revolutions per period
        let steps = 3000usize;
        let dt = q * std::f64::consts::TAU / omega / steps as f64;
        let list = OrderList::parse(&["0.5", "1", "2", "3.5", "10"]).unwrap();
        let mut rot = Rotation {
            cos: [1.0; MAX_ORDERS],
            sin: [0.0; MAX_ORDERS],
            n: list.len(),
        };
        let ks: Vec<f64> = list
            .orders()
            .iter()
            .map(|o| o.value_of(2.0, 10.0))
            .collect();
        for (j, k) in ks.iter().enumerate() {
            let (s, c) = (k * omega * dt).sin_cos();
            rot.cos[j] = c;
            rot.sin[j] = s;
        }
        // amplitude, phase [rad] per order of list; order 1 absent
        let tones = [(0.3, 0.2), (0.0, 0.0), (1.7, -2.0), (0.05, 1.0), (2.5, 3.0)];
        let mut acc = OrderAccumulator::<f64>::new();
        for n in 0..steps {
            let t = n as f64 * dt;
            let v: f64 = 0.9
                + ks.iter()
                    .zip(tones)
                    .map(|(k, (a, ph))| a * (k * omega * t + ph).cos())
                    .sum::<f64>();
            acc.add_values(&rot, &[v, 2.0 * v, 0.0, v, v, v, v]);
        }
        let out = acc.finish(list.len());
        for (j, (a, ph)) in tones.iter().enumerate() {
            let got = out.amplitude[0][j];
            assert!(
                (got - a).abs() < 1e-12,
                "order {}: {got} against {a}",
                ks[j]
            );
            assert!((out.amplitude[1][j] - 2.0 * a).abs() < 1e-12);
            if *a > 0.0 {
                let dph = (out.phase_deg[0][j] - ph.to_degrees() + 540.0) % 360.0 - 180.0;
                assert!(dph.abs() < 1e-9, "order {} phase off by {dph}°", ks[j]);
            }
        }
        assert!(out.amplitude[2].iter().all(|v| *v == 0.0));
    }
}
