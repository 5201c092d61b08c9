"""Controllers: the paper's fxtnn law (19)-(29), the baseline, and open loop."""
