# `make demo`: the three stages through the node graph on a small default.
base: mountain_car.yaml
trials: 5
source: {episodes: 100}
mapping: {iterations: 100000}
target: {episodes: 300}
