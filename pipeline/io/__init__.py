"""Reading recordings: BVH (bvhio hierarchy + NumPy FK), skeleton profiles, Motive CSV."""
