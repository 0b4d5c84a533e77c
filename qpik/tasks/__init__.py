"""Tasks: what a step should achieve, each as an error and its Jacobian."""
