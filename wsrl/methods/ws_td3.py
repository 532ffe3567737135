"""WS-TD3: TD3 warm-started with the behavioural actor only; the critic starts fresh (Fig 1, blue)."""

from wsrl.methods import ACTOR, Method
from wsrl.td3 import TD3

METHOD = Method(
    name="ws_td3",
    summary="warm-start TD3: behavioural actor, fresh critic and buffer",
    agent=TD3,
    loads=(ACTOR,),
)
