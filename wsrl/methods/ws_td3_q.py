"""WS-TD3 + Q: the behavioural actor and the expert's critic (with its target and optimiser) (Fig 1)."""

from wsrl.methods import ACTOR, CRITIC, Method
from wsrl.td3 import TD3

METHOD = Method(
    name="ws_td3_q",
    summary="warm-start TD3 with the expert's critic; fresh buffer",
    agent=TD3,
    loads=(ACTOR, CRITIC),
)
