"""A controller of your own, in a few lines, on the flexible plant and on the Exudyn plant.

The closed loop needs only the controller protocol: ``name``, ``control_rate_hz``, ``measurement`` (which
tracking error the sensors form: "encoders", "platform" or "fused"), ``reset()`` and
``torque(t_s, measurement) -> (3,) N m``. A factory ``factory(run)`` receives the built run (its reference,
nominal model, kinematics) and returns the controller; pass it as ``RunSpec(controller=factory)``.
It runs on the closed loop's Python path, at Python speed (the registry's controllers, whose laws are compiled,
run on the compiled loop; docs/performance.md).

    python examples/own_controller.py [--t-end 1.0] [--load 3] [--out results/own]
"""

import argparse

import numpy as np

import flexrobot


class NominalPD:
    """PD on the drive-space tracking error plus the nominal model's torque at the desired motion.

    tau = tau_nominal(theta_d, theta_d_dot, theta_d_ddot) - K_P e - K_D e_dot, e in rad (paper Eq. 15).
    """

    name = "nominal-pd"
    control_rate_hz = 1000.0
    measurement = "fused"  # encoders at high frequency, the platform tracker below 1 Hz

    def __init__(self, run, kp_Nm_rad=3000.0, kd_Nm_s_rad=60.0):
        self.reference, self.model = run.reference, run.nominal
        self.kp, self.kd = kp_Nm_rad, kd_Nm_s_rad

    def reset(self):
        pass

    def torque(self, t_s, measurement):
        theta_d, theta_d_dot, theta_d_ddot = self.reference.joint(t_s)
        feedforward = self.model.torques(theta_d, theta_d_dot, theta_d_ddot)
        return feedforward - self.kp * measurement.error_rad - self.kd * measurement.error_dot_rad_s


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=1.0, help="simulated time (s)")
    parser.add_argument("--load", type=float, default=3.0, help="payload factor on the plant")
    parser.add_argument("--exudyn-t-end", type=float, default=0.2, help="simulated time on the Exudyn plant (s)")
    parser.add_argument("--out", default=None, help="directory for the flexible plant's results")
    args = parser.parse_args(argv)

    ours = flexrobot.simulate(flexrobot.RunSpec(controller=NominalPD, load=args.load, t_end_s=args.t_end))
    exu = flexrobot.simulate(flexrobot.RunSpec(controller=NominalPD, load=args.load, t_end_s=args.exudyn_t_end,
                                               engine="exudyn"))
    for label, res in (("flexible plant", ours), ("Exudyn plant", exu)):
        peak = np.abs(res.deviation_mm).max(axis=0)
        print(f"{label}: {res.info['status']}, max |p - p_d| X / Y / Z = "
              + " / ".join(f"{v:.3f}" for v in peak) + " mm")
    if args.out:
        ours.save(args.out)
    return ours, exu


if __name__ == "__main__":
    main()
