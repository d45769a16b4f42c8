"""Studies on the batched core (issue #15): tune, Monte Carlo, their files and reports."""
