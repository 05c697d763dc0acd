"""Registry entries (optimizers, controllers, QP solvers, demonstration sets, costs, robots), each chosen by a
config file."""
