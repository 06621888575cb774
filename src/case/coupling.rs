//! Resolution of the `[coupling]` section (`interfaces/README.md`, [`crate::coupling`]).

use super::schema::{
    CaseFile, CouplingRoleSpec, CouplingSyncSpec, OutflowCoordinateSpec, PartnerLossSpec,
};
use super::{CaseError, ResolvedPhase};
use crate::boundaries::open::OpenBoundary;
use crate::coupling::{CouplingConfig, PartnerLoss, MIN_WINDOW_STEPS};
use pipesph_interfaces::{coord_kind, role, service_name, sync_mode, Channel, MAX_PROFILE_POINTS};
use std::path::Path;

fn invalid(f: &Path, key: &str, message: impl Into<String>) -> CaseError {
    CaseError::Invalid {
        file: f.to_path_buf(),
        key: key.into(),
        message: message.into(),
    }
}

/// The resolved coupling of `file`, or `None` without a `[coupling]` section.
pub fn resolve(
    f: &Path,
    file: &CaseFile,
    open: Option<&OpenBoundary>,
    phases: &[ResolvedPhase],
    dt_s: f64,
) -> Result<Option<CouplingConfig>, CaseError> {
    let Some(c) = &file.coupling else {
        return Ok(None);
    };
    if file.dimension != 2 && file.pipe.is_none() {
        return Err(invalid(
            f,
            "coupling",
            "coupling maps profiles across a 2-D channel or a 3-D [pipe]; a 3-D channel is not supported yet",
        ));
    }
    let Some(open) = open else {
        return Err(invalid(
            f,
            "coupling",
            "coupling exchanges the inflow and the outflow: the case needs an [open_boundary]",
        ));
    };
    let service = c.service.clone().unwrap_or_else(|| file.name.clone());
    if let Err(e) = service_name(&service, Channel::Control) {
        let key = if c.service.is_some() {
            "coupling.service"
        } else {
            "name"
        };
        return Err(invalid(f, key, e.to_string()));
    }
    let end = file.time.end_s;
    if !(c.window_s.is_finite() && c.window_s > 0.0 && c.window_s <= end) {
        return Err(invalid(
            f,
            "coupling.window_s",
            format!(
                "must be positive and at most the end time {end} s, got {}",
                c.window_s
            ),
        ));
    }
    if c.window_s < MIN_WINDOW_STEPS * dt_s {
        return Err(invalid(
            f,
            "coupling.window_s",
            format!(
                "{} s is shorter than one time step ({dt_s:.3e} s)",
                c.window_s
            ),
        ));
    }
    for (key, value) in [
        ("coupling.handshake_timeout_s", c.handshake_timeout_s),
        ("coupling.window_timeout_s", c.window_timeout_s),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(invalid(f, key, format!("must be positive, got {value}")));
        }
    }
    if c.max_points == 0 || c.max_points > MAX_PROFILE_POINTS {
        return Err(invalid(
            f,
            "coupling.max_points",
            format!(
                "must lie in [1, {MAX_PROFILE_POINTS}], got {}",
                c.max_points
            ),
        ));
    }
    if phases.len() > pipesph_interfaces::MAX_PHASES {
        return Err(invalid(
            f,
            "phase",
            format!(
                "coupling messages carry at most {} phases, the case has {}",
                pipesph_interfaces::MAX_PHASES,
                phases.len()
            ),
        ));
    }
    let outflow_coord = match c.outflow_coordinate {
        OutflowCoordinateSpec::YOverD => coord_kind::Y_OVER_D,
        OutflowCoordinateSpec::ROverR if file.pipe.is_some() => coord_kind::R_OVER_R,
        OutflowCoordinateSpec::YzOverD if file.pipe.is_some() => coord_kind::YZ_OVER_D,
        OutflowCoordinateSpec::ROverR | OutflowCoordinateSpec::YzOverD => return Err(invalid(
            f,
            "coupling.outflow_coordinate",
            "`r_over_r` (rings about the axis) and `yz_over_d` (cells across the section) need a \
             [pipe]; a channel's outflow is `y_over_d`",
        )),
    };
    Ok(Some(CouplingConfig {
        service,
        role: match c.role {
            CouplingRoleSpec::InletProvider => role::INLET_PROVIDER,
            CouplingRoleSpec::OutletConsumer => role::OUTLET_CONSUMER,
            CouplingRoleSpec::Both => role::BOTH,
        },
        sync: match c.sync {
            CouplingSyncSpec::LockStep => sync_mode::LOCK_STEP,
            CouplingSyncSpec::Parallel => sync_mode::PARALLEL,
            CouplingSyncSpec::FreeRunning => sync_mode::FREE_RUNNING,
        },
        window_s: c.window_s,
        handshake_timeout_s: c.handshake_timeout_s,
        window_timeout_s: c.window_timeout_s,
        on_partner_loss: match c.on_partner_loss {
            PartnerLossSpec::Abort => PartnerLoss::Abort,
            PartnerLossSpec::Hold => PartnerLoss::Hold,
            PartnerLossSpec::Wait => PartnerLoss::Wait,
        },
        max_points: c.max_points,
        t_start_s: 0.0,
        t_end_s: end,
        height_m: open.height_m(),
        y0_m: open.y0_m(),
        pipe_centre_m: match open.section {
            crate::boundaries::profile::CrossSection::Circle { centre_m, .. } => Some(centre_m),
            crate::boundaries::profile::CrossSection::Channel { .. } => None,
        },
        p_ref_pa: file.physics.background_pressure_pa,
        phases: phases
            .iter()
            .map(|p| (p.name.clone(), p.rest_density_kg_m3))
            .collect(),
        // One point per row; per cell of the section's square for (y, z).
        outlet_points: if outflow_coord == coord_kind::YZ_OVER_D {
            open.rows().pow(2) as u32
        } else {
            open.rows() as u32
        },
        outflow_coord,
    }))
}
