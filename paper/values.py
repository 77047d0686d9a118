"""The paper's numbers that ``reproduce`` compares against, with where each is printed.

Section, figure and table numbers are the paper's ("Study of a self-impacting double pendulum").
"""

#: Table 1: fits of eq 22's envelope A exp(-(t/alpha)^beta) to the angular momentum, by chi
TABLE_1 = {
    0.9: {"A": 0.02151, "alpha": 51.3, "beta": 0.81},
    0.8: {"A": 0.02574, "alpha": 21.9, "beta": 0.59},
    0.7: {"A": 0.02258, "alpha": 30.1, "beta": 0.67},
    0.6: {"A": 0.02281, "alpha": 32.0, "beta": 0.655},
    0.0: {"A": 0.02329, "alpha": 49.2, "beta": 0.56},
}

#: Table 2: fits of eq 23, omega(t) = B - C exp(-t/tau), by chi
TABLE_2 = {
    0.9: {"B": 8.54, "C": 0.448, "tau": 24.0},
    0.8: {"B": 8.53, "C": 0.491, "tau": 12.0},
    0.7: {"B": 8.53, "C": 0.449, "tau": 14.8},
    0.6: {"B": 8.52, "C": 0.466, "tau": 15.5},
    0.0: {"B": 8.51, "C": 0.436, "tau": 23.5},
}

IMPACT_DURATION = 2.68e-8        # s, section 2.2.1 (Fig. 3(b))
MEAN_PERIOD = 0.738              # s, section 3.1.1, "averaged out on the asymptotic zone"
R2_MIN = 0.999                   # section 3.1.1: "R^2 value for all the fits is greater than 0.999"
IMPACTS_PER_CYCLE_HIGH = 5       # section 3.1, 0.7 < chi < 1 (and chi = 1, Fig. 4)
IMPACTS_PER_CYCLE_06 = 4         # section 3.1, chi = 0.6
LOSS_EXTREMUM_CHI = 0.8          # section 3.1.2 and conclusion: energy minimum at chi = 0.8
IMPACTS_PER_CYCLE_PLASTIC = 2    # section 3.2, chi = 0
INITIAL_STATE = (-1.0, -1.0, 0.0, 0.0)   # every figure's initial condition

# -- the horizons the paper's figures state (used to decide what a run can judge) ---------------
FIG5_CYCLES = 13                 # Figs. 5 and 11(c-d): phase planes over 13 cycles
FIG6_CYCLES = 25                 # Figs. 6 and 9(a): 25 cycles
ENERGY_TIME = 20.0               # s, section 3.1.2: "the energy remaining in the system after 20 s"
FIG12_CYCLES = 133               # Figs. 12-13 (chi = 0): 133 cycles, the longest run the paper shows
FIG14_SMOOTH_CYCLES = 30         # section 3.2.2, Fig. 14(d): smooth "for 30 odd cycles", then noisy, -> 1
#: s, the horizon the asymptotic-zone claims and Tables 1-2 need: FIG12_CYCLES at 0.74-0.75 s per cycle
#: (100 s holds 133 complete cycles for chi = 0.6..0.9 and 132 for chi -> 0)
PAPER_HORIZON = 100.0
