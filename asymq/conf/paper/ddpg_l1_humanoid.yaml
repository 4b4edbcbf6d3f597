# @package _global_
# L̂1 on humanoid: the paper gives no L̂1 temperature; we use Table 2's DDPG+SMSE one (20).
loss:
  T: 20
