# table1.yaml with the speed monitor's GLR detector instead of the paper's windowed t- and F-tests:
# one test of a joint change in the mean and variance after every sample, an alarm when the
# log-likelihood ratio passes the threshold, then the change point and the new distribution
# estimated apart (and refined while the segment goes on, without a restart).
extends: table1
name: table1-glr

monitor:
  detector: glr
