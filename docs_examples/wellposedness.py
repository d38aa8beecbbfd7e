import math

from ngf_spectral import GLASS_BEADS, JopRheology
from ngf_spectral.analysis.wellposedness import well_posedness
from ngf_spectral.model.barker_gray import RegularisedRheology
from ngf_spectral.model.wellposedness import well_posed_window

jop = JopRheology(GLASS_BEADS)
window = well_posed_window(jop)  # roots of Barker & Gray's C(I), Eq. 3.9
print(f"local mu(I) well-posed for {window.I_min:.4g} < I < {window.I_max:.4g}")  # 0.01938 < I < 0.8492

local = well_posedness(jop, 0.005, A=0.0)  # A = 0, t0 = 0: the local law
ngf = well_posedness(jop, 0.005)  # NGF with the material's A = 0.48, slaved fluidity
regularised = well_posedness(RegularisedRheology(GLASS_BEADS), 0.005, A=0.0)
print(local.bounded, local.sup_growth_rate)  # False inf: Re lambda ~ 716 k^2 (units gamma0, d)
print(ngf.bounded, f"{ngf.sup_growth_rate:.4g} gamma0 at k d = {ngf.k_at_sup:.3g}")  # True 8.627 at 0.155
print(regularised.well_posed_local, regularised.bounded)  # True True
assert not local.bounded and math.isinf(local.sup_growth_rate)
assert ngf.bounded and 8.6 < ngf.sup_growth_rate < 8.7 and regularised.bounded
