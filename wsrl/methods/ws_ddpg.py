"""WS-DDPG: DDPG warm-started like ws_td3 (behavioural actor, fresh critic and buffer, the same phases)."""

from wsrl.ddpg import DDPG
from wsrl.methods import ACTOR, Method

METHOD = Method(
    name="ws_ddpg",
    summary="warm-start DDPG: behavioural actor, fresh critic and buffer (base ddpg)",
    agent=DDPG,
    loads=(ACTOR,),
    base="ddpg",
)
