# @package _global_
# L̂1 on hopper: the paper gives no L̂1 temperature; we use Table 2's DDPG+SMSE one (3).
loss:
  T: 3
