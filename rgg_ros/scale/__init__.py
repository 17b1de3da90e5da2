"""Scale-out: independent chunks fanned out as Ray tasks (``ray_chunks``), training with torch
DistributedDataParallel (``ddp``). Neither imports Ray or starts a process group until asked."""
