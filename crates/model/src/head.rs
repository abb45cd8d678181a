//! The mask head: ASPP (`aspp_decoder`) and the upsampling convs (`conv_upsample.deconv`).
//!
//! ASPP on the 3C input: `convs.0` 1x1, `convs.1..3` 3x3 with dilations 6/12/24,
//! `convs.4` image pooling (global average pool, 1x1 conv `.1`, BN `.2`, ReLU, bilinear back
//! with align_corners = false); every branch conv without bias, then BN + ReLU; the five
//! branches concatenated -> `project` 1x1 conv, BN, ReLU, Dropout2d.
//!
//! Upsampling: `deconv.{0,2,4}` = conv 3x3 (no bias) + BN + ReLU + Dropout2d, each followed
//! by a bilinear x2 (align_corners = true; the odd Sequential indices); `deconv.6.0` conv 3x3
//! to one channel (no bias) -> logits at 8x the grid (112 at 448); finally bilinear to the
//! input size (align_corners = true).

use tch::Tensor;

use super::layers::{Act, Conv2d, ConvBnAct, ConvOpts, Params};

#[derive(Debug)]
pub struct Head {
    aspp_branches: Vec<ConvBnAct>,
    aspp_pool: ConvBnAct,
    project: ConvBnAct,
    stages: Vec<ConvBnAct>,
    last: Conv2d,
    dropout: f64,
}

impl Head {
    pub fn new(
        p: &Params,
        cin: i64,
        aspp: i64,
        rates: [i64; 3],
        widths: [i64; 3],
        dropout: f64,
    ) -> Head {
        let a = p.sub("aspp_decoder");
        let convs = a.sub("convs");
        let mut aspp_branches = vec![ConvBnAct::new(
            &convs.sub(0),
            cin,
            aspp,
            1,
            ConvOpts::default(),
            Act::Relu,
        )];
        for (i, &r) in rates.iter().enumerate() {
            aspp_branches.push(ConvBnAct::new(
                &convs.sub(i + 1),
                cin,
                aspp,
                3,
                ConvOpts::k3(r),
                Act::Relu,
            ));
        }
        let aspp_pool = ConvBnAct::with_indices(
            &convs.sub(4),
            (1, 2),
            cin,
            aspp,
            1,
            ConvOpts::default(),
            Act::Relu,
        );
        let project = ConvBnAct::new(
            &a.sub("project"),
            5 * aspp,
            aspp,
            1,
            ConvOpts::default(),
            Act::Relu,
        );
        let d = p.sub("conv_upsample").sub("deconv");
        let mut stages = Vec::new();
        let mut c = aspp;
        for (i, &w) in widths.iter().enumerate() {
            stages.push(ConvBnAct::new(
                &d.sub(2 * i),
                c,
                w,
                3,
                ConvOpts::k3(1),
                Act::Relu,
            ));
            c = w;
        }
        let last = Conv2d::new(&d.sub(6).sub(0), c, 1, 3, ConvOpts::k3(1));
        Head {
            aspp_branches,
            aspp_pool,
            project,
            stages,
            last,
            dropout,
        }
    }

    /// [B,3C,H,W] -> logits [B,1,out,out].
    pub fn forward_t(&self, x: &Tensor, out: i64, train: bool) -> Tensor {
        let s = x.size();
        let (h, w) = (s[2], s[3]);
        let mut branches: Vec<Tensor> = self
            .aspp_branches
            .iter()
            .map(|b| b.forward_t(x, train))
            .collect();
        let pooled = self
            .aspp_pool
            .forward_t(&x.adaptive_avg_pool2d([1, 1]), train)
            .upsample_bilinear2d([h, w], false, None, None);
        branches.push(pooled);
        let mut y = self
            .project
            .forward_t(&Tensor::cat(&branches, 1), train)
            .feature_dropout(self.dropout, train);
        for stage in &self.stages {
            let z = stage
                .forward_t(&y, train)
                .feature_dropout(self.dropout, train);
            let zs = z.size();
            y = z.upsample_bilinear2d([zs[2] * 2, zs[3] * 2], true, None, None);
        }
        self.last
            .forward(&y)
            .upsample_bilinear2d([out, out], true, None, None)
    }
}
