"""Layer 2: numba kernels (arrays and scalars in, arrays out) and their plain numpy twins."""
