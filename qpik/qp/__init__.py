"""The step's quadratic program: the problem, the methods and QP backends that solve it, and the
checks on their answers."""
