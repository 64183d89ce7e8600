"""Independent symbolic linear stability analysis of thesis §3.2 / Appendix C.

Linearises the 1D model (2.36)-(2.45) about the undamaged, compressed, uniform base state
phi = phi0' = phi0 - |phi*|, phi_g = phi_g0, d = 0, Q0 = 0, for normal modes exp(s t + i k x),
derives A(k) with s [g, f] = A(k) [g, f] (g = phi_g_hat, f = phi_hat) and compares with the printed
(3.4), (C.3)-(C.7).  Run:  python docs/derivations/lsa_sympy.py
"""
import sympy as sp
import numpy as np

x, t, s, k, eps = sp.symbols('x t s k epsilon')
G, F = sp.symbols('ghat fhat')                       # phi_g_hat, phi_hat
phi0, pst, S0, Mr, D, vs = sp.symbols('phi0 phistar S0 M_r D varsigma', positive=True)
cgl, cgs, cgsl = sp.symbols('chi_gl chi_gs chi_gsl')
G1, G2, G3 = sp.symbols('Gamma1 Gamma2 Gamma3', positive=True)
p0p, pg0 = sp.symbols("phi0p phi_g0", positive=True)  # phi0' and phi_g0 kept as free symbols

E = sp.exp(s*t + sp.I*k*x)
phig = pg0 + eps*G*E
phi = p0p + eps*F*E
phil = phi - phig
phis = 1 - phi
dx = lambda f, n=1: sp.diff(f, x, n)

# (2.40a,b) with chi_gst := chi_gsl
Pi_g = sp.log(phig) + phis + (1 - phig)*(cgl*phil + cgs*phis) + cgsl*phis*phil*(1 - 2*phig)
Pi_l = sp.log(phil) + phis + phig*(cgl*(1 - phil) - cgs*phis) + cgsl*phig*phis*(1 - 2*phil)
# (2.39)
Psi_g = Pi_g - G1*dx(phig, 2) - G3/2*dx(phil, 2)
Psi_l = Pi_l - G2*dx(phil, 2) - G3/2*dx(phig, 2)
# (2.42), (2.44); compression (J<1) so sigma'_xx = sigma'_0 (2.41)
J = (1 - phi0)/(1 - phi)
sig = (J - 1/J + vs*sp.log(J)/J)/D
# (2.45)
K = (G1*(phig*dx(phig, 2) - dx(phig)**2/2) + G2*(phil*dx(phil, 2) - dx(phil)**2/2)
     + G3/2*(phig*dx(phil, 2) + phil*dx(phig, 2) - dx(phil)*dx(phig)))
mu_g = Psi_g + sig + K
mu_l = Psi_l + sig + K
# (2.36), (2.37) with Q0 = 0
rhs_g = Mr*dx((1 - phig)*phig*dx(mu_g)) - dx(phig*phil*dx(mu_l))
rhs_f = Mr*dx((1 - phi)*phig*dx(mu_g)) + dx((1 - phi)*phil*dx(mu_l))


def linear(expr):
    # first-order part in eps; every term carries exactly one factor E, which cancels
    lin = sp.expand(sp.diff(expr, eps).subs(eps, 0).doit())
    return sp.expand(sp.powsimp(sp.expand(lin/E)))


lg, lf = linear(rhs_g), linear(rhs_f)
assert not lg.has(x) and not lf.has(x) and not lg.has(t) and not lf.has(t)
A = sp.Matrix([[lg.coeff(G), lg.coeff(F)], [lf.coeff(G), lf.coeff(F)]]).applyfunc(sp.cancel)
assert sp.simplify(lg - A[0, 0]*G - A[0, 1]*F) == 0 and sp.simplify(lf - A[1, 0]*G - A[1, 1]*F) == 0

# ---- decomposition A = -k^2 U (H + k^2 Ntrue) -------------------------------------------------
U1, U2 = Mr*(1 - pg0)*pg0, -(p0p - pg0)*pg0
U3, U4 = Mr*(1 - p0p)*pg0, (1 - p0p)*(p0p - pg0)
U = sp.Matrix([[U1, U2], [U3, U4]])                      # (C.7) as printed
Mmat = (-(U.inv()*A)/k**2).applyfunc(sp.simplify)       # = H + k^2 N_true
H = Mmat.applyfunc(lambda e: sp.simplify(e.subs(k, 0)))
Ntrue = ((Mmat - H)/k**2).applyfunc(sp.simplify)
assert all(sp.diff(e, k) == 0 for e in Ntrue)            # exactly quadratic in k

# true dispersion-relation coefficients: zeta1 k^2 = -tr A, zeta2 k^4 = det A
z1 = sp.expand(sp.simplify(-A.trace()/k**2))
z2 = sp.expand(sp.simplify(A.det()/k**4))
a1, a2 = [sp.simplify(z1.coeff(k, n)) for n in (0, 2)]
b1, b2, b3 = [sp.simplify(z2.coeff(k, n)) for n in (0, 2, 4)]

# ---- printed Appendix C -----------------------------------------------------------------------
el_pr = (2 + vs)*(1/(1 - p0p) + 1/(1 - phi0))/(2*D)
Hgg_p = 1/pg0 - (1 + p0p - 2*pg0)*cgl - (1 - p0p)*cgs - (1 - 4*pg0 + 2*p0p)*(1 - p0p)*cgsl
Hgf_p = -1 + (1 - pg0)*(cgl - cgs) + (1 - 2*p0p + pg0)*(1 - 2*pg0)*cgsl + el_pr
Hlg_p = -1/(p0p - pg0) + (1 - p0p + 2*pg0)*cgl - (1 - p0p)*cgs + (1 + 4*pg0 - 2*p0p)*(1 - p0p)*cgsl
Hlf_p = 1/(p0p - pg0) - 1 - pg0*cgl + pg0*cgs - pg0*cgsl + el_pr
Ngg_p = -(1 - pg0)*G1 - (p0p - pg0)*G2 - (2*pg0 - p0p - 1)*G3/2
Ngf_p = -(pg0 - p0p)*G2 - (1 - pg0)*G3/2
Nlg_p = pg0*G1 - (p0p - pg0 - 1)*G2 - (2*pg0 - p0p + 1)*G3/2
Nlf_p = -(pg0 - p0p + 1)*G2 + pg0*G3/2
Hp = sp.Matrix([[Hgg_p, Hgf_p], [Hlg_p, Hlf_p]])
Np = sp.Matrix([[Ngg_p, Ngf_p], [Nlg_p, Nlf_p]])
dU = U1*U4 - U2*U3
a1_p = U1*Hgg_p + U2*Hlg_p + U3*Hgf_p + U4*Hlf_p
a2_p = -U1*Ngg_p - U2*Nlg_p - U3*Ngf_p - U4*Nlf_p
b1_p = dU*(Hgg_p*Hlf_p - Hgf_p*Hlg_p)
b2_p = dU*(Hlg_p*Ngf_p + Hgf_p*Nlg_p - Hgg_p*Nlf_p - Hlf_p*Ngg_p)
b3_p = dU*(Ngg_p*Nlf_p - Nlg_p*Ngf_p)

# exact elastic derivative d sigma'_0/d phi at phi0'
Jb = (1 - phi0)/(1 - p0p)
el_exact = ((1 - phi0)/(1 - p0p)**2 + (1 + vs*(1 - sp.log(Jb)))/(1 - phi0))/D
phis_ = sp.Symbol('phi_')
dsig = sp.diff(((1 - phi0)/(1 - phis_) - (1 - phis_)/(1 - phi0)
                + vs*sp.log((1 - phi0)/(1 - phis_))*(1 - phis_)/(1 - phi0))/D, phis_).subs(phis_, p0p)
assert sp.simplify(dsig - el_exact) == 0


def report_symbolic():
    names = [['gg', 'gf'], ['lg', 'lf']]
    print('=== A(k) entries (s [g,f] = A [g,f]) ===')
    for i in range(2):
        for j in range(2):
            print(f'A{i+1}{j+1} =', sp.factor_terms(sp.collect(sp.expand(A[i, j]), k)))
    print('\n=== H (true) vs printed (C.3): difference true - printed ===')
    for i in range(2):
        for j in range(2):
            print(f'H_{names[i][j]} true =', sp.simplify(H[i, j]))
            print(f'   true - printed =', sp.simplify(H[i, j] - Hp[i, j]))
    print('\n=== N_true (coefficient of k^2 in linearised mu, i.e. k^4 in s with -U) vs printed (C.4) ===')
    for i in range(2):
        for j in range(2):
            print(f'N_{names[i][j]} true =', sp.collect(sp.expand(Ntrue[i, j]), [G1, G2, G3]),
                  ' | true + printed =', sp.simplify(Ntrue[i, j] + Np[i, j]))
    print('\nelastic part: exact dsigma0/dphi =', el_exact)
    print('             printed           =', el_pr)
    # with printed H but exact elastic term and corrected H_lf, do (C.5),(C.6) reproduce the truth?
    sub = {}
    Hfix = sp.Matrix([[Hgg_p, Hgf_p - el_pr + el_exact],
                      [Hlg_p, Hlf_p - el_pr + el_exact + pg0*cgsl + pg0*(4*p0p - 2*pg0 - 3)*cgsl]])
    assert (Hfix - H).applyfunc(sp.simplify) == sp.zeros(2, 2)
    rep = dict(zip([Hgg_p, Hgf_p, Hlg_p, Hlf_p], list(Hfix)))
    a1_f = U1*Hfix[0, 0] + U2*Hfix[1, 0] + U3*Hfix[0, 1] + U4*Hfix[1, 1]
    b1_f = dU*(Hfix[0, 0]*Hfix[1, 1] - Hfix[0, 1]*Hfix[1, 0])
    b2_f = dU*(Hfix[1, 0]*Ngf_p + Hfix[0, 1]*Nlg_p - Hfix[0, 0]*Nlf_p - Hfix[1, 1]*Ngg_p)
    print('\n(C.5)/(C.6) structure with corrected H and printed N:')
    for nm, tr, pr in [('a1', a1, a1_f), ('a2', a2, a2_p), ('b1', b1, b1_f), ('b2', b2, b2_f), ('b3', b3, b3_p)]:
        print(f'  {nm}: true - formula =', sp.simplify(tr - pr))
    print('det U =', sp.factor(dU))
    # check (3.4) literally: A_printed = -U (H k^2 + N k^4)/... with printed H,N
    A34 = -U*(Hp*k**2 + Np*k**4)
    print('(3.4) literal vs truth, k^4 part (true - literal):',
          (A - A34).applyfunc(lambda e: sp.simplify(sp.expand(e).coeff(k, 4))).applyfunc(sp.factor))


# ---- numerics ---------------------------------------------------------------------------------
syms = [phi0, p0p, pg0, Mr, D, vs, cgl, cgs, cgsl, G1, G2, G3]
f_true = sp.lambdify(syms, [a1, a2, b1, b2, b3], 'numpy')
f_print = sp.lambdify(syms, [a1_p, a2_p, b1_p, b2_p, b3_p], 'numpy')
f_A = sp.lambdify(syms + [k], A, 'numpy')


def args(P, base):
    p0p_v = P['phi0'] - abs(P['phistar'])
    pg0_v = P['S0']*(P['phi0'] if base == 'S0*phi0' else p0p_v)
    return [P['phi0'], p0p_v, pg0_v, P['Mr'], P['D'], P['vs'], P['cgl'], P['cgs'], P['cgsl'],
            P['G1'], P['G2'], P['G3']]


def growth(coef, kk):
    a1_, a2_, b1_, b2_, b3_ = coef
    z1 = a1_ + a2_*kk**2
    z2 = b1_ + b2_*kk**2 + b3_*kk**4
    disc = np.sqrt((z1**2 - 4*z2).astype(complex))
    return np.real(-z1*kk**2/2 + kk**2/2*disc)          # larger real part, (3.6)


def analyse(coef):
    a1_, a2_, b1_, b2_, b3_ = coef
    kk = np.linspace(1e-3, 600, 600001)
    g = growth(coef, kk)
    i = np.argmax(g)
    # refine k*
    kf = np.linspace(kk[max(i-2, 0)], kk[i+2], 20001)
    gf = growth(coef, kf)
    j = np.argmax(gf)
    unstable = kk[g > 0]
    band = (unstable.min(), unstable.max()) if unstable.size else None
    # roots of zeta2 (k^2) for band edges
    r = np.roots([b3_, b2_, b1_])
    rk = sorted(np.sqrt(rr.real) for rr in r if abs(rr.imag) < 1e-12 and rr.real > 0)
    stable_38 = (a1_ > 0) and (b1_ > 0) and ((b2_ > 0) or (4*b1_*b3_ > b2_**2))
    return dict(kstar=kf[j], sstar=gf[j], band=band, zeta2_roots=rk, stable_38=stable_38,
                oscill_at_kstar=bool((a1_ + a2_*kf[j]**2)**2 < 4*(b1_ + b2_*kf[j]**2 + b3_*kf[j]**4)))


FIG31 = dict(phi0=0.5, phistar=0.02, S0=0.55, Mr=50, D=2.0, vs=0.1, cgl=3.5, cgs=3.0, cgsl=0.0,
             G1=1e-4, G2=1e-4, G3=1e-4)
FIG32 = dict(FIG31, S0=0.6, Mr=1, vs=0.0, cgsl=3.5, D=1.0, cgs=2.0)


def critical_D(P, base, which='true', lo=1e-3, hi=10.0):
    """Smallest D where (3.8) fails (bisection; stability monotone in D checked by scan)."""
    f = f_true if which == 'true' else f_print
    st = lambda Dv: (lambda c: (c[0] > 0) and (c[2] > 0) and ((c[3] > 0) or (4*c[2]*c[4] > c[3]**2)))(
        f(*args(dict(P, D=Dv), base)))
    Ds = np.geomspace(lo, hi, 2000)
    flags = np.array([st(Dv) for Dv in Ds])
    changes = np.nonzero(flags[1:] != flags[:-1])[0]
    out = []
    for c in changes:
        a, b = Ds[c], Ds[c+1]
        for _ in range(60):
            m = 0.5*(a + b)
            if st(m) == st(a):
                a = m
            else:
                b = m
        out.append((0.5*(a + b), 'stable->unstable' if st(Ds[c]) else 'unstable->stable'))
    return out


def report_numbers():
    cases = [('Fig3.1 D=2', FIG31), ('Fig3.1 D=0.5', dict(FIG31, D=0.5)), ('Fig3.1 D=0.2', dict(FIG31, D=0.2)),
             ('Fig3.2 set (D=1,chi_gs=2)', FIG32)]
    for name, P in cases:
        for base in ('S0*phi0', "S0*phi0'"):
            for which, f in (('true', f_true), ('printed', f_print)):
                c = [float(v) for v in f(*args(P, base))]
                r = analyse(c)
                print(f"{name:26s} phi_g0={base:8s} {which:7s} a1={c[0]:.5g} a2={c[1]:.4g} b1={c[2]:.5g} "
                      f"b2={c[3]:.4g} b3={c[4]:.4g} | k*={r['kstar']:.3f} s*={r['sstar']:.5g} "
                      f"band={None if r['band'] is None else tuple(round(v, 3) for v in r['band'])} "
                      f"zeta2 roots={[round(v, 3) for v in r['zeta2_roots']]} stable(3.8)={r['stable_38']} "
                      f"oscill@k*={r['oscill_at_kstar']}")
    # cross-check eigenvalue of A directly vs formula at one point
    P = FIG31
    c = [float(v) for v in f_true(*args(P, 'S0*phi0'))]
    r = analyse(c)
    Am = np.array(f_A(*args(P, 'S0*phi0'), r['kstar']), dtype=float)
    print('check: max Re eig A(k*) =', max(np.linalg.eigvals(Am).real), ' vs s* =', r['sstar'])
    for base in ('S0*phi0', "S0*phi0'"):
        for which in ('true', 'printed'):
            print(f'critical D (3.8), Fig3.1 set, phi_g0={base}, {which}:', critical_D(FIG31, base, which))
        print(f'critical D (3.8), Fig3.2 set, phi_g0={base}, true:', critical_D(FIG32, base, 'true'))


def report_extra():
    """Which condition of (3.8) binds at the critical D, and a D scan of the Fig 3.2 set."""
    from scipy.optimize import brentq
    for base in ('S0*phi0', "S0*phi0'"):
        fa1 = lambda Dv: f_true(*args(dict(FIG31, D=Dv), base))[0]
        fb1 = lambda Dv: f_true(*args(dict(FIG31, D=Dv), base))[2]
        fa1p = lambda Dv: f_print(*args(dict(FIG31, D=Dv), base))[0]
        fb1p = lambda Dv: f_print(*args(dict(FIG31, D=Dv), base))[2]
        print(f'Fig3.1 set, phi_g0={base}: a1=0 at D={brentq(fa1, 0.3, 5):.5f} (printed {brentq(fa1p, 0.3, 5):.5f}); '
              f'b1=0 at D={brentq(fb1, 0.3, 5):.5f} (printed {brentq(fb1p, 0.3, 5):.5f})')
    for cgs_v in (2.0, 1.0):
        for Dv in (0.01, 0.1, 0.5, 1.0, 2.0):
            P = dict(FIG32, D=Dv, cgs=cgs_v)
            c = [float(v) for v in f_true(*args(P, 'S0*phi0'))]
            r = analyse(c)
            print(f'Fig3.2 set chi_gs={cgs_v} D={Dv}: a1={c[0]:.4g} b1={c[2]:.4g} b2={c[3]:.3g} '
                  f'k*={r["kstar"]:.2f} s*={r["sstar"]:.4g} band={r["band"]} stable(3.8)={r["stable_38"]}')
    # chi_gsl = 0 variant of the Fig 3.2 set (the LSA of 3.2 assumes chi_gsl = 0)
    P = dict(FIG32, cgsl=0.0)
    for base in ('S0*phi0', "S0*phi0'"):
        c = [float(v) for v in f_true(*args(P, base))]
        r = analyse(c)
        print(f'Fig3.2 set with chi_gsl=0, phi_g0={base}: a1={c[0]:.5g} b1={c[2]:.5g} k*={r["kstar"]:.3f} '
              f's*={r["sstar"]:.5g} band={r["band"]} crit D={critical_D(P, base)}')


if __name__ == '__main__':
    report_symbolic()
    print()
    report_numbers()
    print()
    report_extra()
