# An identity the controller published on P/identity (wire IdentitySample v3), as the plant took
# it (/plant/identity): who was judged from then on. Its texts as read (invalid UTF-8 replaced).
# When, CLOCK_MONOTONIC [ns], and the plant's sample at that time.
uint64 seen_ns
uint64 seq
# Whether the plant took it (this wire version); a refused one names nobody.
bool accepted
string name
string law
string software
string summary
