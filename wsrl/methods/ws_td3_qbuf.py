"""WS-TD3 + Q + buffer: the behavioural actor, the expert's critic and its replay buffer (Fig 1)."""

from wsrl.methods import ACTOR, BUFFER, CRITIC, Method
from wsrl.td3 import TD3

METHOD = Method(
    name="ws_td3_qbuf",
    summary="warm-start TD3 with the expert's critic and replay buffer",
    agent=TD3,
    loads=(ACTOR, CRITIC, BUFFER),
)
