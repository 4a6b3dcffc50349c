"""The paper's own Tables 1 and 2 (20 seeds, 2048 episodes, δ = 20), for side-by-side comparison.

Each entry: method -> (success %, ± , collision %, ±, plans per episode, ±). The paper's Fixed
Frequency (N) rows are matched with the clock reading ``fixed-clock-N``, whose plan counts fit the
paper's (``docs/results/fixed-readings/``).
"""

PAPER_TABLES = {
    "warehouse": {
        "freeze": (68.86, 1.16, 31.98, 1.18, 2.69, 0.09),
        "avoid": (78.99, 2.77, 21.30, 2.38, 4.20, 0.38),
        "fixed-clock-10": (90.02, 1.11, 11.71, 1.14, 4.09, 0.06),
        "fixed-clock-20": (90.26, 0.57, 11.42, 0.63, 3.24, 0.04),
        "fixed-clock-40": (89.61, 0.61, 12.25, 0.58, 3.31, 0.13),
        "fixed-clock-80": (88.26, 1.09, 13.46, 1.16, 2.06, 0.03),
        "full": (92.36, 0.84, 8.87, 0.68, 2.41, 0.10),
    },
    "evade": {
        "freeze": (74.03, 2.13, 25.57, 2.10, 2.45, 0.22),
        "avoid": (84.87, 1.26, 13.88, 1.07, 4.29, 0.33),
        "fixed-clock-10": (88.78, 2.91, 10.17, 2.81, 4.35, 0.11),
        "fixed-clock-20": (89.57, 0.81, 9.15, 0.84, 3.50, 0.07),
        "fixed-clock-40": (87.89, 5.71, 11.11, 5.80, 3.38, 0.12),
        "fixed-clock-80": (87.94, 0.75, 9.57, 0.79, 2.18, 0.05),
        "full": (87.92, 1.70, 8.77, 0.82, 2.34, 0.08),
    },
}
