"""Networks and the maths they are trained and sampled with (the VP schedule and Algorithm 2, the frozen
text encoder, the cluster dictionary): no training loops, no run folders. Imports data/ only."""
