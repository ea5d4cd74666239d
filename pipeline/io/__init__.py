"""Recordings in and out: BVH (reader, writer, NumPy FK), skeleton profiles, Motive CSV."""
