//! The particle store: one structure of arrays, every field declared once.
//!
//! The field list is written once, in the `particle_store!` invocation below; the macro
//! generates the store, a one-particle record, and every operation that touches all columns
//! (push, permute, truncate, length check, byte image), so adding a field cannot leave one of
//! them behind. The integrated state (position, velocity, density) is [`StateFloat`] (`f64`):
//! a step adds a small increment to a large value, and in `f32` an increment below half an
//! ulp of the value is rounded away (at x = 10 m an `f32` ulp is about 1e-6 m, a large
//! fraction of a displacement; a velocity relaxing on a time T stops responding within
//! about ε T/Δt of its equilibrium, 2.6 % for T/Δt = 3.5e5 in `f32`). Pressure and mass are
//! `f32`, as are the rates and every pair sum: they are recomputed each step, never
//! accumulated. `docs/precision.md` lists every field. Each particle has
//! a stable `id`, independent of its array index, which changes whenever the store is
//! re-sorted in Morton order.

/// What a particle is (method.md F.1). Stored as `u8` in the `kind` column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// Ordinary fluid particle: all equations integrated.
    Fluid = 0,
    /// Fixed ghost wall particle (Adami 2012).
    Wall = 1,
    /// Inflow particle with a prescribed state.
    Inflow = 2,
    /// Buffer particle: fluid with relaxation towards the inflow state.
    Buffer = 3,
    /// Outflow particle: frozen velocity and density, deleted at the outlet.
    Outflow = 4,
}

/// Number of particle kinds.
pub const KIND_COUNT: usize = 5;

impl Kind {
    /// All kinds, in code order.
    pub const ALL: [Kind; KIND_COUNT] = [
        Kind::Fluid,
        Kind::Wall,
        Kind::Inflow,
        Kind::Buffer,
        Kind::Outflow,
    ];

    /// The kind stored as `code`, if any.
    pub fn from_code(code: u8) -> Option<Kind> {
        Self::ALL.get(code as usize).copied()
    }

    /// Lower-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Fluid => "fluid",
            Kind::Wall => "wall",
            Kind::Inflow => "inflow",
            Kind::Buffer => "buffer",
            Kind::Outflow => "outflow",
        }
    }

    /// Carries fluid (every kind but walls): wall particles extrapolate from these.
    pub const fn is_fluid_like(self) -> bool {
        !matches!(self, Kind::Wall)
    }

    /// Momentum and continuity are integrated (fluid and buffer).
    pub const fn is_integrated(self) -> bool {
        matches!(self, Kind::Fluid | Kind::Buffer)
    }

    /// Particle shifting applies (fluid, buffer, and outflow with its axial damping).
    pub const fn is_shifted(self) -> bool {
        matches!(self, Kind::Fluid | Kind::Buffer | Kind::Outflow)
    }
}

/// A column type that can be written to a byte image and read back (determinism checks,
/// checkpoints).
pub trait ColumnBytes: Copy {
    /// Bytes per value.
    const SIZE: usize;
    /// Type name in checkpoint headers.
    const NAME: &'static str;
    /// Appends the little-endian bytes of `self`.
    fn append_le(self, out: &mut Vec<u8>);
    /// The value of `SIZE` little-endian bytes.
    fn from_le(bytes: &[u8]) -> Self;
}

macro_rules! column_bytes {
    ($($t:ty),*) => {$(
        impl ColumnBytes for $t {
            const SIZE: usize = size_of::<$t>();
            const NAME: &'static str = stringify!($t);
            #[inline]
            fn append_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            #[inline]
            fn from_le(bytes: &[u8]) -> Self {
                let mut b = [0u8; size_of::<$t>()];
                b.copy_from_slice(bytes);
                <$t>::from_le_bytes(b)
            }
        }
    )*};
}

/// One column of the store as bytes: name (`pos_m_0` for axis 0 of a vector), type, values.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnImage {
    /// Column name.
    pub name: String,
    /// Value type ([`ColumnBytes::NAME`]).
    pub type_name: String,
    /// Little-endian values.
    pub bytes: Vec<u8>,
}

fn column_image<T: ColumnBytes>(name: String, values: &[T]) -> ColumnImage {
    let mut bytes = Vec::with_capacity(values.len() * T::SIZE);
    for &x in values {
        x.append_le(&mut bytes);
    }
    ColumnImage {
        name,
        type_name: T::NAME.to_owned(),
        bytes,
    }
}

/// The column `name` of `n` values of type `T` from `images`, checked.
fn column_from<T: ColumnBytes>(
    images: &[ColumnImage],
    name: &str,
    n: usize,
) -> Result<Vec<T>, String> {
    let image = images
        .iter()
        .find(|c| c.name == name)
        .ok_or_else(|| format!("column {name} is missing"))?;
    if image.type_name != T::NAME || image.bytes.len() != n * T::SIZE {
        return Err(format!(
            "column {name} holds {} bytes of {}, expected {n} values of {}",
            image.bytes.len(),
            image.type_name,
            T::NAME
        ));
    }
    Ok(image.bytes.chunks_exact(T::SIZE).map(T::from_le).collect())
}
column_bytes!(f64, f32, u8, i64);

macro_rules! particle_store {
    (
        vectors { $( $(#[$vdoc:meta])* $v:ident : $vt:ty ),* $(,)? }
        scalars { $( $(#[$sdoc:meta])* $s:ident : $st:ty ),* $(,)? }
    ) => {
        /// Structure-of-arrays particle store in `D` dimensions.
        #[derive(Clone, Debug, PartialEq)]
        pub struct Particles<const D: usize> {
            $( $(#[$vdoc])* pub $v: [Vec<$vt>; D], )*
            $( $(#[$sdoc])* pub $s: Vec<$st>, )*
        }

        /// One particle, as pushed into or read out of the store.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct ParticleRecord<const D: usize> {
            $( $(#[$vdoc])* pub $v: [$vt; D], )*
            $( $(#[$sdoc])* pub $s: $st, )*
        }

        impl<const D: usize> Default for Particles<D> {
            fn default() -> Self {
                Self {
                    $( $v: std::array::from_fn(|_| Vec::new()), )*
                    $( $s: Vec::new(), )*
                }
            }
        }

        impl<const D: usize> Particles<D> {
            /// Bytes one particle takes in the columns.
            pub const BYTES_PER_PARTICLE: usize =
                0 $( + D * size_of::<$vt>() )* $( + size_of::<$st>() )*;

            /// Appends one particle.
            pub fn push(&mut self, r: ParticleRecord<D>) {
                $( for a in 0..D { self.$v[a].push(r.$v[a]); } )*
                $( self.$s.push(r.$s); )*
            }

            /// The particle at array index `i`.
            pub fn record(&self, i: usize) -> ParticleRecord<D> {
                ParticleRecord {
                    $( $v: std::array::from_fn(|a| self.$v[a][i]), )*
                    $( $s: self.$s[i], )*
                }
            }

            /// Reorders every column so that new index `k` holds old index `order[k]`.
            pub fn permute(&mut self, order: &[usize]) {
                $( for a in 0..D { permute_column(&mut self.$v[a], order); } )*
                $( permute_column(&mut self.$s, order); )*
            }

            /// Overwrites the particle at array index `i`.
            pub fn set(&mut self, i: usize, r: ParticleRecord<D>) {
                $( for a in 0..D { self.$v[a][i] = r.$v[a]; } )*
                $( self.$s[i] = r.$s; )*
            }

            /// Removes the particle at `i`, moving the last particle into its slot.
            pub fn swap_remove(&mut self, i: usize) {
                $( for a in 0..D { self.$v[a].swap_remove(i); } )*
                $( self.$s.swap_remove(i); )*
            }

            /// Reserves room for `extra` more particles in every column (the pool of an
            /// open-boundary case: spawning then never reallocates).
            pub fn reserve(&mut self, extra: usize) {
                $( for a in 0..D { self.$v[a].reserve(extra); } )*
                $( self.$s.reserve(extra); )*
            }

            /// Particles the columns hold without reallocating (the smallest column's).
            pub fn capacity(&self) -> usize {
                usize::MAX $( .min(self.$v.iter().map(Vec::capacity).min().unwrap_or(usize::MAX)) )*
                    $( .min(self.$s.capacity()) )*
            }

            /// Keeps the first `n` particles.
            pub fn truncate(&mut self, n: usize) {
                $( for a in 0..D { self.$v[a].truncate(n); } )*
                $( self.$s.truncate(n); )*
            }

            /// True when every column has the same length.
            pub fn lengths_agree(&self) -> bool {
                let n = self.len();
                true $( && self.$v.iter().all(|c| c.len() == n) )* $( && self.$s.len() == n )*
            }

            /// Every column as a named byte image (a vector column: one per axis).
            pub fn column_images(&self) -> Vec<ColumnImage> {
                let mut out = Vec::new();
                $( for a in 0..D { out.push(column_image(format!("{}_{a}", stringify!($v)), &self.$v[a])); } )*
                $( out.push(column_image(stringify!($s).to_owned(), &self.$s)); )*
                out
            }

            /// The store back from [`column_images`](Self::column_images) of `n` particles;
            /// an error names the first missing or malformed column.
            pub fn from_column_images(images: &[ColumnImage], n: usize) -> Result<Self, String> {
                let mut p = Self::default();
                $( for a in 0..D { p.$v[a] = column_from(images, &format!("{}_{a}", stringify!($v)), n)?; } )*
                $( p.$s = column_from(images, stringify!($s), n)?; )*
                Ok(p)
            }

            /// Little-endian byte image of every column, in declaration order.
            pub fn state_bytes(&self) -> Vec<u8> {
                let mut out = Vec::new();
                $( for a in 0..D { for &x in &self.$v[a] { x.append_le(&mut out); } } )*
                $( for &x in &self.$s { x.append_le(&mut out); } )*
                out
            }
        }
    };
}

/// Precision of the integrated state: positions, velocities, densities.
pub type StateFloat = f64;

particle_store! {
    vectors {
        /// Position [m].
        pos_m: StateFloat,
        /// Velocity [m/s]. For walls: the prescribed wall velocity.
        vel_m_s: StateFloat,
    }
    scalars {
        /// Density [kg/m^3].
        rho_kg_m3: StateFloat,
        /// Pressure [Pa], from the equation of state (walls: Adami extrapolation).
        p_pa: f32,
        /// Mass [kg], fixed at creation.
        mass_kg: f32,
        /// Phase index into the case's phase table.
        phase: u8,
        /// [`Kind`] code.
        kind: u8,
        /// Stable particle id, independent of the array index.
        id: i64,
    }
}

impl<const D: usize> Particles<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when the store holds no particle.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Number of particles of each kind, indexed by kind code.
    pub fn count_by_kind(&self) -> [usize; KIND_COUNT] {
        let mut counts = [0; KIND_COUNT];
        for &k in &self.kind {
            if let Some(c) = counts.get_mut(k as usize) {
                *c += 1;
            }
        }
        counts
    }

    /// Number of particles of each kind present, by kind name.
    pub fn counts_by_kind_name(&self) -> std::collections::BTreeMap<String, usize> {
        let counts = self.count_by_kind();
        (0..KIND_COUNT)
            .filter_map(|k| {
                Kind::from_code(k as u8).map(|kind| (kind.name().to_string(), counts[k]))
            })
            .filter(|(_, n)| *n > 0)
            .collect()
    }
}

/// Reorders a column in place of its allocation (the pool's reserved capacity survives).
fn permute_column<T: Copy>(column: &mut Vec<T>, order: &[usize]) {
    let permuted: Vec<T> = order.iter().map(|&i| column[i]).collect();
    column.clear();
    column.extend_from_slice(&permuted);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: i64, x: f64) -> ParticleRecord<2> {
        ParticleRecord {
            pos_m: [x, -x],
            vel_m_s: [x, 0.5],
            rho_kg_m3: 1000.0 + x,
            p_pa: 0.0,
            mass_kg: 1.0,
            phase: 0,
            kind: Kind::Fluid as u8,
            id,
        }
    }

    #[test]
    fn permute_moves_every_column_together() {
        let mut p = Particles::<2>::default();
        for i in 0..5 {
            p.push(record(10 + i, i as f64));
        }
        p.permute(&[4, 2, 0, 1, 3]);
        assert!(p.lengths_agree());
        for k in 0..5 {
            let r = p.record(k);
            let x = (r.id - 10) as f64;
            assert_eq!(r, record(r.id, x));
        }
        assert_eq!(p.id, vec![14, 12, 10, 11, 13]);
        p.truncate(2);
        assert!(p.lengths_agree());
        assert_eq!(p.len(), 2);
    }

    #[test]
    fn kinds_round_trip_their_codes() {
        for k in Kind::ALL {
            assert_eq!(Kind::from_code(k as u8), Some(k));
        }
        assert_eq!(Kind::from_code(9), None);
        assert!(!Kind::Wall.is_fluid_like() && Kind::Outflow.is_fluid_like());
        assert!(Kind::Buffer.is_integrated() && !Kind::Outflow.is_integrated());
    }
}
