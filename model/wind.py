"""Wind: the NED velocity of the air at a time and altitude (SI).

    W(t, h) = W_const + [t >= t_shear]·W_shear + W_profile(h) + u

W_profile is linear in h between the table's rows and held at the end rows outside;
u is the external wind (the FMU's ``wind.n|e|d`` inputs), held over a step.
"""

from .jit import inline
from .parameters import G
from .tables import PROFILE, count_rows, interpolate, slope


@inline
def wind_base(t, u, glob):
    """The part of the wind that does not depend on altitude: W_const + shear + u."""
    wn = glob[G.windfield_n] + u[0]
    we = glob[G.windfield_e] + u[1]
    wd = glob[G.windfield_d] + u[2]
    if t >= glob[G.windfield_shear_time]:
        wn += glob[G.windfield_shear_n]
        we += glob[G.windfield_shear_e]
        wd += glob[G.windfield_shear_d]
    return wn, we, wd


@inline
def wind_add_profile(wn, we, wd, h, tables, count):
    """(wn, we, wd) plus the profile wind at altitude h (``count`` profile rows)."""
    if count > 0:
        wn += interpolate(tables, PROFILE, count, h, 1)
        we += interpolate(tables, PROFILE, count, h, 2)
        wd += interpolate(tables, PROFILE, count, h, 3)
    return wn, we, wd


@inline
def wind_at(t, h, u, glob, tables):
    """Air velocity (N, E, D) [m/s] at time t [s] and altitude h [m], as a tuple."""
    wn, we, wd = wind_base(t, u, glob)
    return wind_add_profile(wn, we, wd, h, tables, count_rows(tables, PROFILE))


@inline
def wind_profile_slope(h, tables, count):
    """d/dh of the profile wind (N, E, D) [1/s] at altitude h (0 outside the table)."""
    if count == 0:
        return 0.0, 0.0, 0.0
    return (slope(tables, PROFILE, count, h, 1), slope(tables, PROFILE, count, h, 2),
            slope(tables, PROFILE, count, h, 3))
