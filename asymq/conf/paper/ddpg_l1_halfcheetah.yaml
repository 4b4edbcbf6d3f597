# @package _global_
# L̂1 on halfcheetah: the paper gives no L̂1 temperature; we use Table 2's DDPG+SMSE one (50).
loss:
  T: 50
