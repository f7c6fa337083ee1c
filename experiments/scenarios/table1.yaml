# The paper's experiment (Table 1): the target's speed distribution changes four times in 700 episodes.
# Everything else is the normal case. Units: distance units and decision steps.
extends: normal
name: table1

monitor:
  window: 50          # the 50 most recent samples of the target's speed (the paper)
  alpha: 0.01         # two tests every 25 samples over ~4000 samples per run: at 0.05 a stationary stream
                      # gives ~10 false restarts per run (measured), at 0.01 about 2
  test_every: 25
  speed: true
  turn: false         # the Table 1 schedule changes only the speed

anytime:
  episodes: 700
  block: 10
  learning_episodes_per_executed: 1000   # 50 strategies x 20 episodes: one generation per executed episode
  schedule:
    - {first: 1, last: 50, mean: 250.0, sd: 33.3}
    - {first: 51, last: 250, mean: 400.0, sd: 10.0}
    - {first: 251, last: 450, mean: 450.0, sd: 10.0}
    - {first: 451, last: 650, mean: 50.0, sd: 16.6}
    - {first: 651, last: 700, mean: 250.0, sd: 33.3}
  block_eval_episodes: 1000
  adopt_episodes: 100        # hypothesis vs current strategy, same 100 model episodes
  initial_strategy: pursue
  seeds: 5
  record: true
  record_every: 1
