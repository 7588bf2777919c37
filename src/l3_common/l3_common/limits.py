"""Size limits shared by the cores and nodes, checked before anything is allocated.

A request or setting over a limit is refused with a ValueError naming the limit (a service
answers INVALID_ARGUMENT).
"""

MAX_TRIALS = 100_000  # trials of a compiled domain (a few floats of state each), cars per mapping batch
MAX_ROBOTS = 1000  # humanoid robots in one PyBullet world (4 links, about 10 PyBullet objects each)
MAX_MAPPING_ITERATIONS = 100_000_000  # Hebbian iterations of one mapping (about 30 s of mountain cars here)
MAX_IMPORT_BYTES = 256 * 1024 * 1024  # a case-base file to import
