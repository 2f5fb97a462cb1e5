"""takes: the take file format — a performance recorded as JSON Lines, its reader (a block at
a time, the file its own index), its writer and the recorder the reader thread feeds. A file
format, not a device: numpy and the standard library; never pygame or puppet/."""
