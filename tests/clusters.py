"""The issue-24 user's cluster, as a case file written once for the tests that use it:
an 11 t capsule under N reefed 35 m ringsails (120 kg each, their air included), 42 m
elastic risers, wind-angle aerodynamics, 12 deg trim angle, C_N_alphadot 0.1, from
3000 m; the canopies 360/N apart."""

from parafmu.model.cases import load_case

CLUSTER = """
[meta]
id = "cluster{n}"
title = "11 t capsule under {n} reefed 35 m ringsail mains from 3000 m"
[system]
chutes = {n}
[capsule]
mass = "11000 kg"
[chute]
mass = "120 kg"
D0 = "35 m"
CA = 0.8
CN_alpha = 0.3
alpha_trim = "12 deg"
CN_alphadot = 0.1
riser_length = "42 m"
riser_stiffness = "200000 N/m"
riser_damping = "3000 N*s/m"
init_flyout = "12 deg"
fill_start = "0 s"
fill_time = "2 s"
fill_exponent = 2
reef_stages = 2
reef1_ratio = 0.10
reef1_CA = 0.8
reef1_trigger = "line_stretch"
reef1_disreef = "8 s"
reef1_fill_time = "2 s"
reef1_fill_exponent = 1
reef2_ratio = 0.30
reef2_CA = 0.8
reef2_trigger = "line_stretch"
reef2_disreef = "14 s"
reef2_fill_time = "3 s"
reef2_fill_exponent = 2
enclosed_volume = "3080 m^3"
added_volume_axial = "2150 m^3"
added_volume_normal = "925 m^3"
{azimuths}
[atmosphere]
model = "us1976"
[aero]
angle = "wind"
[riser]
model = "elastic"
[init]
h = "3000 m"
v_d = "60 m/s"
[run]
stop_time = "{stop_time}"
step = "0.05 s"
"""


def cluster_file(folder, n=4, reefed=True, stop_time="700 s"):
    """The case file of the N-canopy cluster in ``folder`` (reefed, or written with no
    inflation and no reefing), its path."""
    azimuths = "\n".join(f'[chute.{k + 1}]\ninit_azimuth = "{360 * k / n:g} deg"'
                         for k in range(1, n))
    text = CLUSTER.format(n=n, azimuths=azimuths, stop_time=stop_time)
    if not reefed:
        text = text.replace('fill_start = "0 s"\n', "").replace("reef_stages = 2",
                                                                 "reef_stages = 0")
    path = folder / f"cluster{n}{'' if reefed else '_open'}.toml"
    path.write_text(text)
    return path


def cluster(folder, n=4, reefed=True):
    """The cluster's parameters (see :func:`cluster_file`)."""
    return load_case(cluster_file(folder, n, reefed)).params


