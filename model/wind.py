"""Wind: the NED velocity of the air at a time and altitude (SI).

    W(t, h) = W_const + [t >= t_shear]·W_shear + W_profile(h) + u

W_profile is linear in h between the table's rows and held at the end rows outside;
u is the external wind (the FMU's ``wind.n|e|d`` inputs), held over a step.
"""

from .jit import inline, kernel
from .parameters import G


@inline
def wind_at(t, h, u, glob, profile):
    """Air velocity (N, E, D) [m/s] at time t [s] and altitude h [m], as a tuple."""
    wn = glob[G.windfield_n] + u[0]
    we = glob[G.windfield_e] + u[1]
    wd = glob[G.windfield_d] + u[2]
    if t >= glob[G.windfield_shear_time]:
        wn += glob[G.windfield_shear_n]
        we += glob[G.windfield_shear_e]
        wd += glob[G.windfield_shear_d]
    rows = profile.shape[0]
    if rows == 0:
        return wn, we, wd
    if h <= profile[0, 0]:
        k, w = 0, 0.0
    elif h >= profile[rows - 1, 0]:
        k, w = rows - 1, 0.0
    else:
        k = 0
        while profile[k + 1, 0] <= h:
            k += 1
        w = (h - profile[k, 0]) / (profile[k + 1, 0] - profile[k, 0])
    if w > 0.0:
        wn += profile[k, 1] + w * (profile[k + 1, 1] - profile[k, 1])
        we += profile[k, 2] + w * (profile[k + 1, 2] - profile[k, 2])
        wd += profile[k, 3] + w * (profile[k + 1, 3] - profile[k, 3])
    else:
        wn += profile[k, 1]
        we += profile[k, 2]
        wd += profile[k, 3]
    return wn, we, wd
