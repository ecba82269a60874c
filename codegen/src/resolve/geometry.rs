//! Phase 2 for the geometry: frames (their tree and rotations), bodies, points and
//! links, every name resolved to its index.

use super::*;

impl Resolver<'_> {
    /// A frame by name, in declaration order; `None` for `world`.
    pub(super) fn find_frame(&self, s: &Spanned<String>, entity: &str) -> Result<Option<usize>, SpecError> {
        if s.get_ref() == "world" {
            return Ok(None);
        }
        self.frame_list.iter().position(|f| f == s.get_ref()).map(Some).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::UnknownFrame {
                    name: s.get_ref().clone(),
                    suggestions: closest_names(s.get_ref(), self.frame_list.iter().copied().chain(["world"])),
                },
            )
        })
    }

    /// The frame an entity is fixed in, in the resolved order (not `world`).
    pub(super) fn frame_of(&self, s: &Spanned<String>, entity: &str) -> Result<usize, SpecError> {
        self.find_frame(s, entity)?.map(|i| self.new_index[i]).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::Invalid("entities must be fixed in a frame other than `world`".into()),
            )
        })
    }

    /// Frames: parents resolved, cycles refused, parents ordered before children.
    pub(super) fn frames(&mut self) -> Result<Vec<Frame>, SpecError> {
        let spec = self.spec;
        let mut parents = Vec::new();
        for f in &spec.frame {
            parents.push(self.find_frame(&f.parent, &format!("frame \"{}\"", f.name.get_ref()))?);
        }
        let order = self.frame_order(&parents)?;
        self.new_index = vec![0; order.len()];
        for (new, &old) in order.iter().enumerate() {
            self.new_index[old] = new;
        }
        let mut frames = Vec::new();
        for &old in &order {
            let f = &spec.frame[old];
            let entity = format!("frame \"{}\"", f.name.get_ref());
            let offset = match &f.offset {
                Some(o) => vec3(&self.ctx, &self.scope, o, &entity, "offset")?,
                None => [Expr::Num(0.0), Expr::Num(0.0), Expr::Num(0.0)],
            };
            let (rotation, slide) = match &f.slide {
                None => (self.frame_rotation(f, &entity)?, None),
                Some(slide) => (None, Some(self.frame_slide(f, slide, &entity)?)),
            };
            frames.push(Frame {
                name: f.name.get_ref().clone(),
                parent: parents[old].map(|p| self.new_index[p]),
                offset,
                rotation,
                slide,
            });
        }
        Ok(frames)
    }

    /// The frames in an order with every parent before its children (depth first);
    /// a cycle among parents is an error naming it.
    pub(super) fn frame_order(&self, parents: &[Option<usize>]) -> Result<Vec<usize>, SpecError> {
        let n = self.spec.frame.len();
        let mut order: Vec<usize> = Vec::new();
        let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
        for start in 0..n {
            let mut path = Vec::new();
            let mut cur = Some(start);
            while let Some(i) = cur {
                match state[i] {
                    2 => break,
                    1 => {
                        let pos = path.iter().position(|&p| p == i).expect("on path");
                        let mut cycle: Vec<String> =
                            path[pos..].iter().map(|&p: &usize| self.frame_list[p].to_string()).collect();
                        cycle.push(self.frame_list[i].to_string());
                        let f = &self.spec.frame[i];
                        return Err(self.ctx.err(
                            f.parent.span(),
                            format!("frame \"{}\"", f.name.get_ref()),
                            ErrorKind::FrameCycle { cycle },
                        ));
                    }
                    _ => {
                        state[i] = 1;
                        path.push(i);
                        cur = parents[i];
                    }
                }
            }
            for &p in path.iter().rev() {
                state[p] = 2;
                order.push(p);
            }
        }
        Ok(order)
    }

    /// A frame's slide: an axis and a translation coordinate (and no `angle`).
    fn frame_slide(
        &self,
        f: &crate::spec::FrameDecl,
        slide: &Spanned<String>,
        entity: &str,
    ) -> Result<(Axis, usize), SpecError> {
        let ctx = &self.ctx;
        if let Some(a) = &f.angle {
            return Err(ctx.err(
                a.span(),
                entity,
                ErrorKind::Invalid("a frame slides or turns: `slide` or `angle`".into()),
            ));
        }
        let Some(a) = &f.axis else {
            return Err(ctx.err(slide.span(), entity, ErrorKind::Invalid("`slide` needs an `axis`".into())));
        };
        let name = slide.get_ref();
        let k = self.scope.coordinates.iter().position(|c| c == name).ok_or_else(|| {
            ctx.err(
                slide.span(),
                entity,
                ErrorKind::UnknownCoordinate {
                    name: name.clone(),
                    suggestions: closest_names(name, self.scope.coordinates.iter().copied()),
                },
            )
        })?;
        if !self.is_translation(name) {
            return Err(ctx.err(
                slide.span(),
                entity,
                ErrorKind::Invalid(format!(
                    "`{name}` is a rotation: a frame slides by a `kind = \"translation\"` coordinate"
                )),
            ));
        }
        Ok((axis(ctx, a, entity)?, k))
    }

    /// A frame's rotation: an axis and an angle that is an integer combination of
    /// coordinates plus a constant, or none.
    pub(super) fn frame_rotation(
        &self,
        f: &crate::spec::FrameDecl,
        entity: &str,
    ) -> Result<Option<(Axis, Angle)>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        match (&f.axis, &f.angle) {
            (None, None) => Ok(None),
            (Some(a), Some(angle)) => {
                let ax = axis(ctx, a, entity)?;
                let e = parse_text(ctx, angle.span(), entity, angle.get_ref())?;
                for n in e.names() {
                    if !scope.parameters.contains(&n.as_str()) && !scope.coordinates.contains(&n.as_str()) {
                        return Err(ctx.err(angle.span(), entity, scope.unknown(&n)));
                    }
                    if self.is_translation(&n) {
                        return Err(ctx.err(
                            angle.span(),
                            entity,
                            ErrorKind::Invalid(format!("`{n}` is a translation: an angle takes rotation coordinates")),
                        ));
                    }
                }
                let (multiples, consts) = linear_angle(&e, &scope.coordinates).ok_or_else(|| {
                    ctx.err(angle.span(), entity, ErrorKind::NonlinearAngle { text: angle.get_ref().text() })
                })?;
                let constant = consts.into_iter().fold(None, |acc: Option<Expr>, (k, e)| {
                    let term = match k {
                        1 => e,
                        -1 => Expr::Neg(Box::new(e)),
                        k => Expr::Mul(Box::new(Expr::Num(k as f64)), Box::new(e)),
                    };
                    Some(match acc {
                        None => term,
                        Some(a) => Expr::Add(Box::new(a), Box::new(term)),
                    })
                });
                let multiples = multiples.into_iter().filter(|(_, k)| *k != 0).collect();
                Ok(Some((ax, Angle { multiples, constant })))
            }
            (Some(a), None) => Err(ctx.err(a.span(), entity, ErrorKind::Invalid("`axis` needs an `angle`".into()))),
            (None, Some(a)) => Err(ctx.err(a.span(), entity, ErrorKind::Invalid("`angle` needs an `axis`".into()))),
        }
    }

    pub(super) fn bodies(&self) -> Result<Vec<Body>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        let mut bodies = Vec::new();
        for b in &self.spec.body {
            let entity = format!("body \"{}\"", b.name.get_ref());
            bodies.push(Body {
                name: b.name.get_ref().clone(),
                frame: self.frame_of(&b.frame, &entity)?,
                mass: sexpr(ctx, scope, &b.mass, &entity, "mass")?,
                com: vec3(ctx, scope, &b.com, &entity, "com")?,
                inertia: inertia(ctx, scope, &b.inertia, &b.inertia_diag, &entity, b.name.span())?,
            });
        }
        Ok(bodies)
    }

    pub(super) fn points(&self) -> Result<Vec<Point>, SpecError> {
        let mut points = Vec::new();
        for p in &self.spec.point {
            let entity = format!("point \"{}\"", p.name.get_ref());
            points.push(Point {
                name: p.name.get_ref().clone(),
                frame: self.frame_of(&p.frame, &entity)?,
                at: vec3(&self.ctx, &self.scope, &p.at, &entity, "at")?,
            });
        }
        Ok(points)
    }

    /// A point by name.
    pub(super) fn find_point(&self, points: &[Point], s: &Spanned<String>, entity: &str) -> Result<usize, SpecError> {
        points.iter().position(|p| p.name == *s.get_ref()).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::UnknownPoint {
                    name: s.get_ref().clone(),
                    suggestions: closest_names(s.get_ref(), points.iter().map(|p| p.name.as_str())),
                },
            )
        })
    }

    /// Links: pins on two different bodies, a hinge axis, a stroke of two values.
    pub(super) fn links(&self, points: &[Point], frames: &[Frame]) -> Result<Vec<Link>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        let mut links = Vec::new();
        for l in &self.spec.link {
            let entity = format!("link \"{}\"", l.name.get_ref());
            let from = self.find_point(points, &l.from, &entity)?;
            let to = self.find_point(points, &l.to, &entity)?;
            if points[from].frame == points[to].frame {
                return Err(ctx.err(
                    l.to.span(),
                    &entity,
                    ErrorKind::LinkPinsOnSameBody {
                        from: points[from].name.clone(),
                        to: points[to].name.clone(),
                        frame: frames[points[from].frame].name.clone(),
                    },
                ));
            }
            let stroke = match &l.stroke {
                None => None,
                Some(s) => {
                    if s.get_ref().len() != 2 {
                        return Err(ctx.err(
                            s.span(),
                            &entity,
                            ErrorKind::Invalid("`stroke` must be [min, max]".into()),
                        ));
                    }
                    let lo = param_expr(ctx, scope, s.span(), &entity, "stroke", &s.get_ref()[0])?;
                    let hi = param_expr(ctx, scope, s.span(), &entity, "stroke", &s.get_ref()[1])?;
                    Some([lo, hi])
                }
            };
            links.push(Link {
                name: l.name.get_ref().clone(),
                from,
                to,
                hinge: axis(ctx, &l.hinge_axis, &entity)?,
                mass: sexpr(ctx, scope, &l.mass, &entity, "mass")?,
                com_distance: sexpr(ctx, scope, &l.com_distance, &entity, "com_distance")?,
                inertia: inertia(ctx, scope, &l.inertia, &l.inertia_diag, &entity, l.name.span())?,
                stroke,
            });
        }
        Ok(links)
    }
}
