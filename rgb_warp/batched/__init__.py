"""Many closed-loop episodes stepped together: E worlds, the prior batched over E, E planners as one batch of
E x N rollouts (rgb_warp.batched.runner)."""
