/* chains.cl: the Markov-chain program, one stage per file. */
#include "seed.cl"
#include "mutate.cl"
#include "evaluate.cl"
#include "accept.cl"
#include "splat.cl"
