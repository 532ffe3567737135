"""WS-SAC: SAC warm-started like ws_td3: π_β is the Gaussian's mean (so the mean action, which evaluation
uses, is π_β's action at step 0), a fresh critic and buffer, the same phases."""

from wsrl.methods import ACTOR, Method
from wsrl.sac import SAC

METHOD = Method(
    name="ws_sac",
    summary="warm-start SAC: π_β as the Gaussian's mean, fresh critics and buffer (base sac)",
    agent=SAC,
    loads=(ACTOR,),
    base="sac",
)
