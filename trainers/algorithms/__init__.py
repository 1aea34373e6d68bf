"""The imitation algorithms, one short file each: only what differs from the base."""
