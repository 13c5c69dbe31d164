"""The paper's method, equation by equation: fitness (1)–(6), the PSO–BA optimiser (9)–(16), the
LS repair (17)–(22), the range sensors and obstacle avoidance (ODA) (23)–(24), and the robot loop
that combines them (``method``)."""
