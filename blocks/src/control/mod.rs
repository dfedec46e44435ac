//! Control blocks: the PID controller and the linear dynamic blocks (first-order lag,
//! limited/resettable integrator, transfer function, state space, discrete transfer
//! function, filtered derivative, lead-lag, notch).

pub mod linear;
pub mod pid;

pub use linear::{
    DiscreteTf, FilteredDerivative, FirstOrderLag, Integrator, LeadLag, Siso, StateSpace,
    TransferFunction,
};
pub use pid::Pid;

use servoscope_engine::registry::BuildFn;
use servoscope_engine::{BlockKind, Registry};

/// Adds the control kinds to `r`.
pub fn register(r: &mut Registry) {
    let kinds: [(&'static str, &'static str, BuildFn); 11] = [
        ("pid", "PID on e = r - y: direction-dependent kp, dead band, clamps, anti-windup, continuous or discrete", pid::build),
        ("first_order_lag", "tau dy/dt = gain u - y", linear::build_first_order_lag),
        ("integrator", "y = x0 + integral of u, optional limits and reset input", linear::build_integrator),
        ("transfer_function", "num(s)/den(s), proper, controllable canonical form", linear::build_transfer_function),
        ("state_space", "dx/dt = A x + B u, y = C x + D u", linear::build_state_space),
        ("discrete_tf", "num(z^-1)/den(z^-1) at a fixed sample time", linear::build_discrete_tf),
        ("derivative", "filtered derivative s / (tf s + 1)", linear::build_derivative),
        ("lead_lag", "gain (t_lead s + 1) / (t_lag s + 1)", linear::build_lead_lag),
        ("notch", "(s^2 + 2 zeta_z w s + w^2) / (s^2 + 2 zeta_p w s + w^2)", linear::build_notch),
        ("second_order", "gain wn^2 / (s^2 + 2 zeta wn s + wn^2)", linear::build_second_order),
        ("high_pass", "first-order high-pass gain (s/wc) / (s/wc + 1)", linear::build_high_pass),
    ];
    for (name, summary, build) in kinds {
        r.add(BlockKind {
            name,
            category: "control",
            summary,
            build,
        });
    }
}
