study: smoke
commit: 630573b27e4fdf2629dcae65991b3a280dfd2297
stage_commits:
  results/config.yaml: 630573b27e4fdf2629dcae65991b3a280dfd2297
  results/diagnostics/config.yaml: 630573b27e4fdf2629dcae65991b3a280dfd2297
  results/envs/HalfCheetah-v5/config.yaml: 45a973badf4a61f5bf75a83234c8c9889811f00e
  results/figures/config.yaml: 630573b27e4fdf2629dcae65991b3a280dfd2297
  results/findings.config.yaml: 4b7d8e811282308963fb76c0db783c2d39cca234
  results/paper_comparison.config.yaml: 630573b27e4fdf2629dcae65991b3a280dfd2297
config_digest: 0fa601c82867
platform:
  cpu: AMD EPYC (cpu family 25, model 17, stepping 1)
  machine: x86_64
  aten_cpu_capability: AVX512
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  mujoco: 3.11.0
  gymnasium: 1.4.0
date: '2026-12-21T05:00:31+00:00'
core_hours: 0.212
jobs_measured: 104
runs: 60
shared_checkpoints:
  data/experts/HalfCheetah-v5/30/expert.pt: dc92f2477e0c8a70ad669dae0dd8ee7a5f91ea6bf4209cb702b53f9a65396dbe
  data/experts/HalfCheetah-v5/5/expert.pt: 8e72512a70f431a5c85fe861700bd4f1a1aab475629d2da60f8895665844bff2
  data/bc/FetchPush-v4/scripted/actor.pt: 54020c5f69fff90efa8760366583a0490163a980efdfac60dce3a1b5d85bf349
  data/bc/HalfCheetah-v5/30/actor.pt: 0b1ee1215e8f4c8227cbef7bb2bef118e9e1be5cee75ff9267c1ced9756fbf8f
  data/bc/HalfCheetah-v5/5/actor.pt: 59bb500006743066d4c38bdf2e50b398e3cfc829da09376bad0c3615a3c8ba32
  data/bc_sources/LunarLanderContinuous-v3/lander_demos/actor.pt: ed65d35d6d69bbce3f988b5ed95fc6519d330ac1131728ea4887399bfef1158d
files:
  curves.parquet: 7177ef8e7b5fee4474553ba6717672b48f8b011ccc85d7f97d969e5c2a1f0c57
  run_metrics.parquet: de3c48e3ba74c39871c760e483879485d4b47746a13ed0d322104926a5232310
  summary.parquet: 1c11f0b3dfa9ec5ce1bc96ef887d17ca533d92645d147a11a10575a4df60e3d6
  findings.parquet: 1bf752c9a7d6e58a25978f3577f2a1ea6b8356fdc3b6e5a9d534ef2c797bab5d
  findings.md: 9032b3a94bf8550af8b492b5e4638f5a617721d62fee4430f2bfb9d9b1e4b9c4
  comparisons.parquet: 5ffc853d6b363ae59a23490fa420624d2dc5046478473ca727ce5a2a5a65a4de
  paper_comparison.md: a7c8a8c11b3d5328f6824bde5551369aa2404e3340b8f041df43a13eff030085
  paper_comparison.parquet: 1a9a12cf9e5351547b465975bda2acc7169db3a2727fe7bb354756f32397966f
  figures/fig10_bc_policy_penalty.png: 0805b82194b8671ac42cb73ff5bde4bf2c3b554ee2264f27eee3d50e8791cfd9
  figures/fig11_ccl_pqd.png: bb58122e9b18c4d8e14adbef1337eeba0c68a790dd417cc1cd4b0ff812c9011b
  figures/fig11_todays_baselines.png: 2f25b7ba2e958142addc005452092fd4c48a79624b6c8afe977d008417abb0ee
  figures/fig12_pareto.png: 768547dac4b6221123b5de2cb9f6923c9e56321c2d9d954bc9e480f1e233c22f
  figures/fig1_warmstart_variants.png: 15fec11a89b8774e02a17ff54dff7c62bd5a3527fb59bb8b0d3ae9727de4b391
  figures/fig2_expert_levels.png: 36f9c36be995f177e4429adabb73c066ad4632aa30c1948fa20bf3790c61a3f1
  figures/fig3_ws_vs_scratch.png: 52aec77f64c21b0da1f61b34afbeaa22ea589bef7b7aae118a13cfb0406b3bc4
  figures/fig8_grad_clip.png: efc929380e01b2627608dce7a3f1f7c71c8574c57e2639b532db3fd715573141
  tables/table1.csv: c3dc91be57ed67ebe83c56e78682337dd85ad61f68b395dbd8fbc890451398ea
  tables/table1.md: b0593d1771f677e26f4b9f1de8542851dc17f1d13f452100c2a1f270f5f38b0a
  tables/table1.tex: 6822202bdacd3ef65e9dbd86d96d706120c2e30b1926f773f89711a50431e78e
